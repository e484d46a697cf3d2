"""Speed of the body models: load time, forward (full mesh / proxy, batch 1 and 4) with and
without backward to every parameter, and peak memory.

    ANNY_CACHE_DIR=~/.cache/anny python benchmarks/bodies.py --repeats 10 --threads 1
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time

import torch


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def timed(fn, repeats: int) -> list[float]:
    fn()  # warm-up (kernel compilation, allocator)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    from recon.bodies import BodyParams, load_body_model, pose_preset

    start = time.perf_counter()
    model = load_body_model("anny", device=args.device)
    load_s = time.perf_counter() - start
    print(f"device {args.device}, torch threads {torch.get_num_threads()}, repeats {args.repeats}")
    print(
        f"load (full + proxy + part sets, warm anny cache): {load_s:.2f} s, "
        f"peak RSS {peak_rss_mb():.0f} MB"
    )

    rows = []
    for batch in (1, 4):
        pose = model.pose_from_dict(pose_preset("walking")).expand(batch, -1, -1).clone()
        base = model.rest_params(batch)
        for full, proxy, label in (
            (True, False, "full"),
            (False, True, "proxy"),
            (True, True, "full+proxy"),
        ):
            for backward in (False, True):

                def step(full=full, proxy=proxy, backward=backward, pose=pose, base=base):
                    leaves = [
                        pose.clone(),
                        base.phenotype.clone(),
                        base.rotation.clone(),
                        base.translation.clone(),
                        base.scale.clone(),
                    ]
                    if backward:
                        for leaf in leaves:
                            leaf.requires_grad_()
                    with torch.set_grad_enabled(backward):
                        out = model(BodyParams(*leaves), full=full, proxy=proxy)
                        total = sum(
                            t.sum() for t in (out.vertices, out.proxy_vertices) if t is not None
                        )
                        if backward:
                            total.backward()
                    if args.device.startswith("cuda"):
                        torch.cuda.synchronize()

                times = [1e3 * t for t in timed(step, args.repeats)]
                rows.append(
                    (
                        label,
                        batch,
                        "fwd+bwd" if backward else "fwd",
                        statistics.median(times),
                        min(times),
                        max(times),
                    )
                )

    print("\n| mesh | batch | pass | median ms | min ms | max ms |")
    print("|---|---|---|---|---|---|")
    for label, batch, kind, median, low, high in rows:
        print(f"| {label} | {batch} | {kind} | {median:.1f} | {low:.1f} | {high:.1f} |")
    print(f"\npeak RSS {peak_rss_mb():.0f} MB")


if __name__ == "__main__":
    main()
