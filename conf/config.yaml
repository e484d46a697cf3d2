# recon-run: the main job. Every group below is one concern; options live in conf/<group>/.
# Schema: recon/config.py (the dataclass Config, registered as recon_schema).
defaults:
  - recon_schema
  - _self_
  - data: synth
  - body: anny
  - method: ours
  - ablation: full
  - occlusion: default
  - optim: default
  - render: default
  - tracker: rerun
  - cache: default

# Name of the multirun folder (multirun/<name>); re-running a sweep with the same name finds
# its jobs there and skips those already done.
name: sweep

hydra:
  run:
    # Microseconds: single runs started in parallel never share a folder.
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: multirun/${name}
    subdir: ${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        # Keys that do not change results stay out of the job folder's name.
        exclude_keys:
          - experiment
          - name
          - data.root
          - cache.dir
          - cache.enabled
          - optim.threads
          - hydra/launcher
          - hydra.launcher.n_jobs
