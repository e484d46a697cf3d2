name: no_collision
group: paper
collision: false
