"""Convert a libpanda CAN CSV (``Time,Buffer,Bus,MessageID,Message,MessageLength``, as in the
public VerifiedCAN recordings) to ``candump -L`` text: bus N becomes ``canN``.

    .venv/bin/python scripts/libpanda_csv_to_candump.py IN.csv OUT.candump.log

The two RAV4 recordings in ``data/rav4_2019/`` were made with it (``SOURCE.md`` there).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path


def convert(src: Path, dst: Path) -> int:
    """Write ``dst`` from ``src``; return the number of frames. Refuses to overwrite ``src``."""
    if dst.exists() and dst.resolve() == src.resolve():
        raise SystemExit(f"error: {dst}: the output is the input")
    frames = 0
    with src.open(newline="") as f, dst.open("w") as out:
        for line_no, row in enumerate(csv.DictReader(f), start=2):
            try:
                length = int(row["MessageLength"])
                payload = row["Message"][-2 * length :] if length else ""
                out.write(f"({float(row['Time']):.6f}) can{int(row['Bus'])} "
                          f"{int(row['MessageID']):03X}#{payload.upper()}\n")  # fmt: skip
            except (KeyError, TypeError, ValueError) as exc:
                raise SystemExit(f"error: {src}:{line_no}: not a libpanda CAN row ({exc})") from None
            frames += 1
    return frames


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("src", type=Path)
    parser.add_argument("dst", type=Path)
    args = parser.parse_args(argv)
    print(f"{convert(args.src, args.dst)} frames written to {args.dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
