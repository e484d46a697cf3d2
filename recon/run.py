"""``recon-run``: the main job, a Hydra app over the config tree in ``conf/``.

    recon-run                                         # method=ours on the built-in suite
    recon-run method=phosa data.root=DIR data.limit=4
    recon-run -m 'ablation=glob(*)' occlusion.iou_threshold=0.0,0.1,0.3
    recon-run -m +experiment=ablation_grid hydra/launcher=joblib

A single run writes ``outputs/<date>/<time>/``; a sweep writes ``multirun/<name>/<overrides>/``
per job, so re-running the same sweep finds its jobs and skips those already done. Each job
folder holds ``.hydra/``, ``status.json``, ``metrics.csv``, ``scenes/`` and ``recordings/``.
A failed job records why and lets the sweep go on; a single run whose job failed (or whose
every scene failed) exits non-zero.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from recon.config import CONFIG_DIR, register_configs


def job(cfg: DictConfig) -> None:
    """Hydra's task function: run one job in Hydra's output folder."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from recon.harness import run_job

    hydra_cfg = HydraConfig.get()
    status = run_job(cfg, Path(hydra_cfg.runtime.output_dir), tuple(hydra_cfg.overrides.task))
    if hydra_cfg.mode != RunMode.MULTIRUN and status.status == "failed":
        raise SystemExit(1)


def main() -> None:
    import hydra

    register_configs()
    app = hydra.main(config_path=str(CONFIG_DIR), config_name="config", version_base="1.3")(job)
    app()


if __name__ == "__main__":
    main()
