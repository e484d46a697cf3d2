device: auto   # cpu | cuda | auto
# torch CPU threads per job (1 is steadiest when jobs share cores); the object pose search
# runs its batches of hypotheses on this many threads (the same fits, bit for bit): a lone
# job on a 2-core machine takes optim.threads=2
threads: 1
seed: 0
