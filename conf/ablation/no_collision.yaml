name: no_collision
collision: false
