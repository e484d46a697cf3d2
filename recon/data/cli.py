"""``recon-synth``: generate synthetic benchmark scenes with exact 3D ground truth."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from recon.errors import ReconError


def _parser() -> argparse.ArgumentParser:
    from recon.data.synth import ALL_KINDS, KINDS

    p = argparse.ArgumentParser(
        prog="recon-synth",
        description="Generate benchmark scenes (image.png, camera.json, gt/ in recon-scene/1, "
                    "init/humans.json with a simulated regressor output). Same seed -> "
                    "byte-identical files.")
    p.add_argument("--out", required=True, type=Path, help="output folder (created)")
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--count", type=int, default=8, help="number of scenes (default 8)")
    p.add_argument("--kind", choices=ALL_KINDS, default=None,
                   help=f"scene kind; default cycles through {', '.join(KINDS)} "
                        "(uneven, people and objects not all on one flat ground, only by name)")
    p.add_argument("--version", choices=("v3", "v2", "v1"), default="v3",
                   help="benchmark version: v3 (default; v2 with every object at a real adult "
                        "size, the method's size prior), v2 (held-out object shapes, varied "
                        "cameras, realistic regressor) or v1 (the earlier benchmark)")
    p.add_argument("--device", default="cpu", help="torch device for posing bodies")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.count < 1:
        print("recon-synth: --count must be at least 1", file=sys.stderr)
        return 2
    try:
        from tqdm import tqdm

        from recon.bodies import load_body_model
        from recon.data.generate import generate_suite
        from recon.objects import load_library

        start = time.perf_counter()
        model = load_body_model("anny", device=args.device)
        library = load_library()
        bar = tqdm(total=args.count, desc="scenes", disable=None)
        folders = generate_suite(args.out, args.seed, args.count, args.kind, model, library,
                                 progress=lambda _: bar.update(1), version=args.version)
        bar.close()
        took = time.perf_counter() - start
    except ReconError as err:
        print(f"recon-synth: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"recon-synth: cannot write to {args.out}: {err.strerror or err}", file=sys.stderr)
        return 2
    print(f"wrote {len(folders)} scenes to {args.out} in {took:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
