"""First-run timing: the main job (``recon-run`` with its defaults) with an EMPTY disk cache.

    python benchmarks/cold_run.py [--work DIR] [-- OVERRIDES ...]

Points ``RECON_CACHE_DIR`` at a new empty folder (so the built-in suite is generated, and
every render, SDF grid, object fit and stage is computed), keeps ``ANNY_CACHE_DIR`` as it is
(the body model's own cache, warm after its first use), runs ``recon-run`` under
``/usr/bin/time -v`` and prints the wall time, the peak resident memory, the job's own time
and the mean per-stage times over its ok scenes, from status.json.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

BIN = Path(sys.executable).parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", help="folder for the cache and the outputs (default: a new "
                                       "temporary folder)")
    parser.add_argument("overrides", nargs="*", help="extra recon-run overrides")
    args = parser.parse_args()
    work = Path(args.work or tempfile.mkdtemp(prefix="recon-cold-"))
    cache = work / "cache"
    if cache.exists() and any(cache.iterdir()):
        print(f"{cache}: not empty; a cold run needs an empty cache", file=sys.stderr)
        return 2
    cache.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "RECON_CACHE_DIR": str(cache)}
    out = work / "job"
    cmd = ["/usr/bin/time", "-v", str(BIN / "recon-run"), f"hydra.run.dir={out}",
           *args.overrides]
    done = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True)
    (work / "time.txt").write_text(done.stderr[-4000:])  # /usr/bin/time -v's report, kept
    if done.returncode != 0:
        print(done.stdout[-2000:] + done.stderr[-4000:], file=sys.stderr)
        return 1
    wall = re.search(r"Elapsed \(wall clock\) time.*: (\S+)", done.stderr).group(1)
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr).group(1))
    status = json.loads((out / "status.json").read_text())
    scenes = status["scenes"]
    scenes = list(scenes.values()) if isinstance(scenes, dict) else scenes
    ok = [s for s in scenes if s["status"] == "ok"]
    stages: dict[str, list[float]] = {}
    for scene in ok:
        for stage, seconds in (scene.get("stages") or {}).items():
            stages.setdefault(stage, []).append(seconds)
    print(f"recon-run {' '.join(args.overrides)} with an empty RECON_CACHE_DIR "
          f"(ANNY_CACHE_DIR={os.environ.get('ANNY_CACHE_DIR', 'default')}, warm)")
    print(f"  wall clock: {wall}   peak RSS: {rss_kb / 1024:.0f} MiB")
    print(f"  job: {status['seconds']:.1f} s for {len(ok)}/{len(scenes)} ok scenes")
    for stage, values in stages.items():
        print(f"  stage {stage}: mean {sum(values) / len(values):.2f} s per scene")
    size = sum(p.stat().st_size for p in cache.rglob("*") if p.is_file()) / 1e6
    print(f"  cache written: {size:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
