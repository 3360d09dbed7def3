"""The figures of ``docs/results.md``: ``uavplan report`` of run directories, as small PNGs.

Usage (from the repository root, with the ``plot`` extra)::

    python docs/figures/make.py RUN_DIR [RUN_DIR ...] [--figures map2d map3d ...] [--width 760]

Each run's report is built into a temporary folder; the chosen figures are scaled to
``--width`` pixels and reduced to a 96-colour palette, and written as
``docs/figures/<run directory name>-<figure>.png``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image

HERE = Path(__file__).resolve().parent


def small_png(src: Path, dest: Path, width: int) -> None:
    """Scale ``src`` to ``width`` pixels wide (never up) and save it palettised as ``dest``."""
    with Image.open(src) as im:
        im = im.convert("RGB")
        if im.width > width:
            im = im.resize((width, round(im.height * width / im.width)), Image.LANCZOS)
        im.quantize(colors=96, method=Image.Quantize.MEDIANCUT).save(dest, optimize=True)


def main(argv: list[str] | None = None) -> int:
    """Build the reports of the given runs and copy the chosen figures, small; exit status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--figures", nargs="+", default=["map2d"])
    ap.add_argument("--width", type=int, default=760)
    args = ap.parse_args(argv)
    for run in args.runs:
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run([sys.executable, "-m", "orchestrator", "report", str(run), "--out",
                            tmp], check=True, stdout=subprocess.DEVNULL)
            for fig in args.figures:
                dest = HERE / f"{run.name}-{fig}.png"
                small_png(Path(tmp) / f"{fig}.png", dest, args.width)
                print(f"{dest.relative_to(HERE.parent.parent)}  {dest.stat().st_size // 1024} KiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
