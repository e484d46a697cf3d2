name: no_collision_ramp
group: extra
collision_ramp: false
