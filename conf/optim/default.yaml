device: auto   # cpu | cuda | auto
threads: 1     # torch CPU threads per job (1 is steadiest when jobs share cores)
seed: 0
