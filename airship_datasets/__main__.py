"""Command line: ``python -m airship_datasets <dataset> [options]``: (re)generate a shipped
dataset folder (deterministic for a seed)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import __version__


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m airship_datasets",
                                description="Generate synthetic ANSYS FSI datasets of flexible "
                                            "airships (the project's shipped datasets).")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="dataset", required=True)
    s = sub.add_parser("reference", help="the paper's airship (data/raw/reference)")
    s.add_argument("--out-dir", type=Path, default=Path("data/raw/reference"),
                   help="folder to write (replaced when complete)")
    s.add_argument("--nodes", type=int, default=2000,
                   help="surface-mesh nodes (the paper's mesh: 31664)")
    s.add_argument("--seed", type=int, default=20260313, help="random seed of the histories")
    s.add_argument("--name", default="reference", help="dataset name in the manifest")
    s = sub.add_parser("skyship_b", help="an 80 m high-altitude vehicle (data/raw/skyship_b)")
    s.add_argument("--out-dir", type=Path, default=Path("data/raw/skyship_b"),
                   help="folder to write (replaced when complete)")
    s.add_argument("--nodes", type=int, default=None, help="surface-mesh nodes")
    s.add_argument("--seed", type=int, default=None, help="random seed")
    s = sub.add_parser("lowalt_a", help="a 45 m low-altitude vehicle, 1 km, 5-30 m/s "
                       "(data/raw/lowalt_a, docs/lowalt_a_dataset.md)")
    s.add_argument("--out-dir", type=Path, default=Path("data/raw/lowalt_a"),
                   help="folder to write (replaced when complete)")
    s = sub.add_parser("vehicle", help="a plausible random vehicle drawn from a seed "
                       "(docs/generated_vehicles.md)")
    s.add_argument("--seed", type=int, required=True, help="the draw's seed")
    s.add_argument("--out-dir", type=Path, required=True,
                   help="folder to write (replaced when complete)")
    s.add_argument("--small", action="store_true",
                   help="the cheap variant of the same vehicle (coarser mesh, 3 x 3 x 2 "
                        "conditions), as the tests draw it")
    return p


def main(argv: list[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    t0 = time.perf_counter()
    if a.dataset == "reference":
        from .generate import generate

        generate(a.out_dir, n_nodes=a.nodes, seed=a.seed, name=a.name)
    elif a.dataset == "lowalt_a":
        from . import third

        third.generate(a.out_dir)
    elif a.dataset == "vehicle":
        from .vehicles import describe, draw, write

        spec = draw(a.seed, small=a.small)
        write(spec, a.out_dir)
        print(describe(spec), file=sys.stderr)
    else:
        from . import second

        kw = {k: v for k, v in (("n_nodes", a.nodes), ("seed", a.seed)) if v is not None}
        second.generate(a.out_dir, **kw)
    print(f"{a.dataset} written to {a.out_dir} in {time.perf_counter() - t0:.1f} s",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
