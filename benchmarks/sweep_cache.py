"""The ablation grid (every ablation, or ``--ablations``, x 3 thresholds) with the disk cache
cold, then warm.

    python benchmarks/sweep_cache.py [--count 2 | --data DIR | --builtin SPLIT]
        [--ablations all|A,B,...] [--launcher joblib --n-jobs 2] [--full] [--work DIR]

Scenes: a small suite generated with ``recon-synth`` (``--count``), a folder of scene folders
(``--data``), or every scene of a split of the built-in suite (``--builtin test``: its 24
scenes; the suite is taken from ``$RECON_CACHE_DIR/suites`` when it is there, else
generated). Runs ``recon-run -m +experiment=ablation_grid`` into a fresh stage cache (cold:
the jobs share the human and object stages through it as they go), runs it again under another
sweep name so no job is skipped but every stage is reused (warm), and prints both wall times
and the jobs' states. By default the method runs with the ``smoke`` iteration counts, so the
totals show what the cache saves more than optimisation time; ``--full`` uses the method's own
settings.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def bench_config_dir(root: Path, full: bool) -> Path:
    """A config dir adding ``+experiment=bench``: the ablation grid, optionally smoke-sized."""
    folder = root / "conf" / "experiment"
    folder.mkdir(parents=True, exist_ok=True)
    parents = ["ablation_grid"] if full else ["ablation_grid", "smoke"]
    lines = ["# @package _global_", "defaults:", *[f"  - {p}" for p in parents],
             "  - _self_", "", "data:", "  limit: null"]
    (folder / "bench.yaml").write_text("\n".join(lines) + "\n")
    return root / "conf"


def cache_megabytes(cache: Path) -> float:
    return sum(p.stat().st_size for p in cache.rglob("*") if p.is_file()) / 1e6


def sweep(name: str, args: argparse.Namespace, conf: Path, data: Path, work: Path,
          env: dict) -> tuple[float, dict[str, int]]:
    command = [str(BIN / "recon-run"), "-m", "--config-dir", str(conf), "+experiment=bench",
               f"name={name}", "tracker=none"]
    command += ([f"data.split={args.builtin}", "data.suite_scenes=null"] if data is None
                else [f"data.root={data}"])
    if args.ablations != "all":
        command.append(f"ablation={args.ablations}")
    if args.launcher == "joblib":
        command += ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={args.n_jobs}"]
    start = time.perf_counter()
    done = subprocess.run(command, cwd=work, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"recon-run failed ({done.returncode}):\n{done.stderr[-3000:]}")
    states: dict[str, int] = {}
    for status_file in (work / "multirun" / name).glob("*/status.json"):
        state = json.loads(status_file.read_text())["status"]
        states[state] = states.get(state, 0) + 1
    return seconds, states


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=2, help="scenes in the generated suite")
    scenes = parser.add_mutually_exclusive_group()
    scenes.add_argument("--data", type=Path, help="an existing folder of scene folders")
    scenes.add_argument("--builtin", metavar="SPLIT", help="every scene of this split of the "
                        "built-in suite (e.g. test)")
    parser.add_argument("--ablations", default="all",
                        help="'all' (conf/ablation) or a comma-separated list of them")
    parser.add_argument("--launcher", choices=("basic", "joblib"), default="basic")
    parser.add_argument("--n-jobs", type=int, default=2, help="joblib workers")
    parser.add_argument("--full", action="store_true", help="the method's own iterations")
    parser.add_argument("--work", type=Path, help="working folder (default: a temp folder)")
    args = parser.parse_args()

    work = args.work or Path(tempfile.mkdtemp(prefix="recon-sweep-cache-"))
    work.mkdir(parents=True, exist_ok=True)
    cache = work / "cache"
    env = {**os.environ, "RECON_CACHE_DIR": str(cache)}
    data = args.data
    if args.builtin is not None:
        from recon.data.suite import default_cache_dir

        cache.mkdir(parents=True, exist_ok=True)
        suites = default_cache_dir() / "suites"
        if suites.is_dir():  # the generated suite itself, not a stage result
            (cache / "suites").symlink_to(suites)
    elif data is None:
        data = work / "suite"
        start = time.perf_counter()
        subprocess.run([str(BIN / "recon-synth"), "--out", str(data), "--seed", "0",
                        "--count", str(args.count)], check=True, capture_output=True)
        print(f"suite: {args.count} scenes generated in {time.perf_counter() - start:.1f} s")
    conf = bench_config_dir(work, args.full)

    cold_s, cold_states = sweep("cold", args, conf, data, work, env)
    cold_mb = cache_megabytes(cache)
    warm_s, warm_states = sweep("warm", args, conf, data, work, env)
    jobs = sum(cold_states.values())
    scenes = f"built-in {args.builtin} split" if args.builtin else str(data)
    print(f"ablation grid ({args.ablations}), {jobs} jobs on {scenes}, "
          f"launcher={args.launcher}"
          f"{f' n_jobs={args.n_jobs}' if args.launcher == 'joblib' else ''}, "
          f"{'full' if args.full else 'smoke'} iterations, work folder {work}")
    print(f"  cold cache: {cold_s:7.1f} s   jobs {cold_states}   cache {cold_mb:.1f} MB")
    print(f"  warm cache: {warm_s:7.1f} s   jobs {warm_states}   "
          f"cache {cache_megabytes(cache):.1f} MB")
    print(f"  warm / cold: {warm_s / cold_s:.2f}")


if __name__ == "__main__":
    main()
