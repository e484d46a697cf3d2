"""Build time and size of the object exemplar library.

    .venv/bin/python benchmarks/objects.py
"""

from __future__ import annotations

import time

from recon.objects import build_library


def main(repeats: int = 3) -> None:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        lib = build_library()
        times.append(time.perf_counter() - start)
    print(f"build_library: best {min(times):.3f} s of {repeats}")
    print(f"{'exemplar':24s} {'faces':>6s} {'verts':>6s} {'longest m':>9s}  parts")
    for name in lib.names:
        ex = lib.get(name)
        print(f"{name:24s} {len(ex.faces):6d} {len(ex.vertices):6d} "
              f"{ex.longest_dimension:9.3f}  {', '.join(ex.parts)}")


if __name__ == "__main__":
    main()
