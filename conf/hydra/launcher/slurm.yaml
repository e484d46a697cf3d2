# @package hydra
# The way to a cluster: recon-run -m +experiment=ablation_grid hydra/launcher=slurm
#   hydra.launcher.partition=<partition> [hydra.launcher.account=<account>]
# Every job is one Slurm array task; submitit keeps its logs in <sweep dir>/.submitit/.
# Point cache.dir (or RECON_CACHE_DIR) at a shared file system so jobs share cached work.
defaults:
  - submitit_slurm@launcher

launcher:
  timeout_min: 120
  cpus_per_task: 2
  mem_gb: 16
  gpus_per_node: null
  partition: null
  account: null
  array_parallelism: 64

callbacks:
  # Job states from squeue where the cluster keeps no accounting (no sacct).
  slurm_queue:
    _target_: recon.harness.slurm_queue.SlurmQueueStatus
