"""``recon-study``: build, serve, export and tally forced-choice studies."""

from __future__ import annotations

import argparse
import ipaddress
import sys
from pathlib import Path

from eval import forced_choice
from eval.study import export, runs
from recon.errors import ReconError

DESCRIPTION = """Forced-choice user study: which of two reconstructions of the same image looks
better. Typical use:
  recon-study build --a RUN_A --b RUN_B --out STUDY
  recon-study serve STUDY            (raters open http://127.0.0.1:8000/)
  recon-study export STUDY -o responses.csv
  recon-study tally STUDY
  recon-study screenshot STUDY -o study.png   (the first trial page, headless Chromium)"""


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return args.handler(args)
    except ReconError as err:
        print(f"recon-study: error: {err}", file=sys.stderr)
        return 1


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="recon-study", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(required=True, metavar="COMMAND")

    b = sub.add_parser("build", help="render the trials of a new study folder",
                       description="Pair the same scenes of two runs (or of a sweep's reference "
                       "ablation and each other job) into trials with randomised sides, a "
                       "hidden key and catch trials.")
    b.add_argument("--a", type=Path, help="run folder of method A (the reference, 'ours')")
    b.add_argument("--b", type=Path, help="run folder of method B")
    b.add_argument("--sweep", type=Path, help="sweep folder: compare the reference ablation's "
                   "job with every other job")
    b.add_argument("--reference-ablation", default="full",
                   help="ablation of the reference job in --sweep (default: full)")
    b.add_argument("--scenes", nargs="+", help="only these scenes (default: all common ones)")
    b.add_argument("--catch-rate", type=float, default=0.1,
                   help="catch trials per real trial (default: 0.1)")
    b.add_argument("--seed", type=int, default=0, help="seed of the side randomisation")
    b.add_argument("--size", type=int, default=384, help="long side of each view in pixels")
    b.add_argument("--views", nargs="+", default=["overlay", "side"],
                   help="pictures of each reconstruction, from overlay side top "
                   "(default: overlay side)")
    b.add_argument("--out", type=Path, required=True, help="new study folder")
    b.set_defaults(handler=_build)

    s = sub.add_parser("serve", help="serve a study to raters over HTTP")
    s.add_argument("study", type=Path)
    s.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default: loopback only; 0.0.0.0 for a LAN)")
    s.add_argument("--port", type=_port, default=8000, help="TCP port (default: 8000)")
    s.add_argument("--quiet", action="store_true", help="do not log each request")
    s.set_defaults(handler=_serve)

    g = sub.add_parser("screenshot", help="a PNG of the first trial page as a rater sees it")
    g.add_argument("study", type=Path)
    g.add_argument("-o", "--out", type=Path, required=True, help="the PNG to write")
    g.set_defaults(handler=_screenshot)

    e = sub.add_parser("export", help="write the responses CSV (methods joined from the key)")
    e.add_argument("study", type=Path)
    e.add_argument("-o", "--output", help="output file, '-' for stdout "
                   "(default: STUDY/responses.csv)")
    e.set_defaults(handler=_export)

    t = sub.add_parser("tally", help="print the Table 2/3 style markdown table")
    t.add_argument("sources", nargs="+", type=Path,
                   help="study folders and/or responses CSV files")
    t.add_argument("--reference", help="method A of every comparison (default: the study's)")
    t.add_argument("--max-catch-failure", type=float,
                   default=forced_choice.DEFAULT_MAX_CATCH_FAILURE,
                   help="exclude raters failing more than this share of catch trials "
                   "(default: 0.25)")
    t.add_argument("--title", help="heading above the table")
    t.set_defaults(handler=_tally)

    p = sub.add_parser("proxy", help="judge a study's trials automatically from metrics",
                       description="Fill a responses CSV for the study's real trials from "
                       "per-scene metric tables (CSV or parquet with columns scene, metric, "
                       "value; lower is better), labelled automatic (rater proxy:BASIS).")
    p.add_argument("study", type=Path)
    p.add_argument("--metrics", nargs="+", required=True, metavar="METHOD=FILE",
                   help="metrics table of each method label in the study")
    p.add_argument("--basis", default="E-metrics", help="judge name: rater proxy:BASIS")
    p.add_argument("--metric", nargs="+", dest="metric_names", help="only these metrics")
    p.add_argument("--tolerance", type=float, default=1e-6,
                   help="mean metrics closer than this are judged equal")
    p.add_argument("-o", "--output", type=Path, required=True)
    p.set_defaults(handler=_proxy)
    return parser


def _screenshot(args: argparse.Namespace) -> int:
    from eval.study.screenshot import screenshot

    print(f"wrote {screenshot(args.study, args.out)}")
    return 0


def _port(text: str) -> int:
    if not text.isdigit() or not 0 <= int(text) <= 65535:
        raise argparse.ArgumentTypeError(f"'{text}' is not a port number in 0-65535")
    return int(text)


def _build(args: argparse.Namespace) -> int:
    from eval.study.build import BuildSettings, build_study

    if args.sweep is not None:
        if args.a is not None or args.b is not None:
            raise ReconError("give either --sweep or --a and --b, not both")
        reference, others, notes = runs.sweep_pairs(args.sweep, args.reference_ablation)
        for note in notes:
            print(f"recon-study: {note}", file=sys.stderr)
        pairs = [(reference, other) for other in others]
    elif args.a is not None and args.b is not None:
        a, b = runs.read_run(args.a), runs.read_run(args.b)
        if a.label == b.label:
            a = runs.relabel(a, f"{a.label} ({a.path.name})")
            b = runs.relabel(b, f"{b.label} ({b.path.name})")
            if a.label == b.label:
                raise ReconError(f"runs {args.a} and {args.b} have the same method label "
                                 f"'{a.label}'; expected two different runs")
        pairs = [(a, b)]
    else:
        raise ReconError("give --a RUN_A and --b RUN_B, or --sweep SWEEP")
    settings = BuildSettings(args.catch_rate, args.seed, args.size,
                             tuple(args.scenes) if args.scenes else None, tuple(args.views))
    study = build_study(pairs, args.out, settings)
    print(f"study '{study['id']}' in {args.out}: {study['trials']} trials "
          f"({study['catch_trials']} catch trials), seed {study['seed']}")
    for c in study["comparisons"]:
        print(f"  {c['a']} vs {c['b']}: {len(c['scenes'])} scenes")
    return 0


def _serve(args: argparse.Namespace) -> int:
    from eval.study.server import make_server

    server = make_server(args.study, args.host, args.port, quiet=args.quiet)
    host, port = server.server_address[:2]
    print(f"serving study {server.app.study_id} ({len(server.app.trials)} trials) at "
          f"http://{host}:{port}/ - Ctrl-C stops", flush=True)
    if not _is_loopback(args.host):
        print("warning: listening beyond this machine: anyone who can reach this address can "
              "answer (there is no login); use it only on a trusted network", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
        server.app.store.close()
    return 0


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def _export(args: argparse.Namespace) -> int:
    rows, notes = export.study_responses(args.study)
    for note in notes:
        print(f"recon-study: {note}", file=sys.stderr)
    if args.output == "-":
        sys.stdout.write(forced_choice.responses_csv(rows))
        return 0
    out = Path(args.output) if args.output else Path(args.study) / "responses.csv"
    forced_choice.write_responses(rows, out)
    print(f"{len(rows)} responses written to {out}")
    return 0


def _tally(args: argparse.Namespace) -> int:
    rows, reference = [], args.reference
    for source in args.sources:
        if source.is_dir():
            found, notes = export.study_responses(source)
            reference = reference or export.study_reference(source)
        else:
            parsed = forced_choice.read_responses(source)
            found, notes = list(parsed.responses), [f"{source}: skipped {p}"
                                                     for p in parsed.problems]
        for note in notes:
            print(f"recon-study: {note}", file=sys.stderr)
        rows += found
    result = forced_choice.tally(rows, reference, args.max_catch_failure)
    print(forced_choice.markdown_table(result, args.title), end="")
    return 0


def _proxy(args: argparse.Namespace) -> int:
    tables = {}
    for item in args.metrics:
        method, sep, file = item.partition("=")
        if not sep or not method or not file:
            raise ReconError(f"--metrics item '{item}'; expected METHOD=FILE")
        tables[method] = _read_metrics(Path(file))
    responses, skipped = forced_choice.proxy_judge(
        export.proxy_trials(args.study), tables, args.basis, args.metric_names, args.tolerance)
    for note in skipped:
        print(f"recon-study: not judged: {note}", file=sys.stderr)
    forced_choice.write_responses(responses, args.output)
    print(f"{len(responses)} automatic responses (rater proxy:{args.basis}) written to "
          f"{args.output}")
    return 0


def _read_metrics(file: Path):
    import pandas as pd

    if not file.is_file():
        raise ReconError(f"{file}: metrics table not found")
    try:
        return pd.read_parquet(file) if file.suffix == ".parquet" else pd.read_csv(file)
    except Exception as err:  # noqa: BLE001 - any parse failure is a bad file
        raise ReconError(f"{file}: unreadable metrics table ({err})") from None


if __name__ == "__main__":
    raise SystemExit(main())
