model: anny
topology: default
collision_topology: notoes_collapse5pc
