"""``recon-report``: a markdown report of a sweep, with pictures.

    recon-report multirun/sweep                          # multirun/sweep/report.md
    recon-report multirun/sweep -o reports/example/report.md --pictures 2

The PNGs go to a folder beside the report (``report_files/`` for ``report.md``) and are
linked by relative paths, so the report and its folder can be moved together.
"""

from __future__ import annotations

import argparse
import shlex
import sys

from eval.report.document import ReportOptions, write_report
from eval.report.judge import AUTO, CHOICES
from recon.errors import ReconError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="recon-report",
        description="Write a markdown report of a sweep (or one job folder): what was run, "
                    "Table 1 (metrics per method, paired over common scenes, and per scene kind), "
                    "Table 1b (medians, catastrophe rates), objects per category, per scene "
                    "where ours wins and loses, Table 2 (ours against each baseline), Table 3 "
                    "(ablations against full, paper and extra blocks), with automatic "
                    "proxy-judge forced choices, a τ "
                    "plot, loss curves, a gallery of the worst scenes, timings (cache hits "
                    "marked) and failed jobs.")
    parser.add_argument("sweep", help="sweep folder (multirun/<name>) or one job folder")
    parser.add_argument("-o", "--output", help="report file, .md (default SWEEP/report.md)")
    parser.add_argument("--pictures", type=int, default=2, metavar="N",
                        help="gallery: the N worst scenes per headline metric (default 2; 0 "
                             "for none)")
    parser.add_argument("--picture-size", type=int, default=384, metavar="PX",
                        help="size in pixels of each rendered view (default 384)")
    parser.add_argument("--judge", choices=CHOICES, default=AUTO,
                        help="what the proxy judge decides by (default auto: ground-truth "
                             "errors on scenes with ground truth, E-metrics elsewhere)")
    parser.add_argument("--study", action="append", default=[], metavar="STUDY",
                        help="a recon-study folder whose people's answers go into Table 2 "
                             "(repeatable)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the proxy-judge trials' side assignment (default 0)")
    parser.add_argument("--tie", type=float, default=0.01, metavar="M",
                        help="per-scene centroid differences up to M metres count as ties in "
                             "the per-scene tallies (default 0.01; set it to the method's own "
                             "noise: what a re-run at float-rounding level moves a scene by)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.pictures < 0 or args.picture_size < 8:
        print("recon-report: error: --pictures must be >= 0 and --picture-size >= 8 "
              f"(got {args.pictures}, {args.picture_size})", file=sys.stderr)
        return 2
    if not args.tie >= 0:
        print(f"recon-report: error: --tie must be a distance >= 0 in metres (got {args.tie})",
              file=sys.stderr)
        return 2
    shown = sys.argv[1:] if argv is None else argv
    options = ReportOptions(args.pictures, args.picture_size, args.judge, args.seed,
                            tuple(args.study), shlex.join(["recon-report", *shown]), args.tie)
    try:
        report = write_report(args.sweep, args.output, options)
    except ReconError as err:
        print(f"recon-report: error: {err}", file=sys.stderr)
        return 2
    for problem in report.problems:
        print(f"recon-report: warning: {problem}", file=sys.stderr)
    print(f"wrote {report.path} and {len(report.files)} files beside it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
