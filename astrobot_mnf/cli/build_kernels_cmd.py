"""``astrobot-mnf build-kernels``: the ahead-of-time build of the compiled kernels."""

from __future__ import annotations

import argparse
import os
import sys


def register(sub) -> None:
    """Add the ``build-kernels`` command."""
    p = sub.add_parser(
        "build-kernels",
        help="build the compiled kernels ahead of time (faster start, no numba at run time)",
        description="Compile the per-step kernels once with numba.pycc into C extensions "
        "in the user cache (ASTROBOT_MNF_KERNEL_DIR, else $XDG_CACHE_HOME/astrobot-mnf/"
        "kernels), keyed by their source, numba, numpy and Python versions. Later runs "
        "load them and never import numba; without a build they use numba's JIT. Needs "
        "a C compiler: without one this prints a note and exits 0 (the JIT stays).",
    )
    p.add_argument("--force", action="store_true", help="rebuild even where a build exists")
    p.add_argument("--strict", action="store_true", help="exit 1 when the build cannot be done")
    p.set_defaults(func=_build)


def _build(args: argparse.Namespace) -> int:
    from astrobot_mnf.native.build import BuildError, build_all

    try:
        done = build_all(force=args.force, log=lambda line: print(line, file=sys.stderr))
    except BuildError as exc:
        print(f"astrobot-mnf: {exc}; the kernels stay on numba's JIT", file=sys.stderr)
        return 1 if args.strict else 0
    built = sum(1 for _, s in done.values() if s > 0)
    dirs = sorted({os.path.dirname(os.path.dirname(p)) for p, _ in done.values()})
    print(f"kernels: {built} built, {len(done) - built} already built, in {', '.join(dirs)}")
    return 0
