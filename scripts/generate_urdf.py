#!/usr/bin/env python3
"""Rebuild robots/harpy_urdf/harpy.urdf from robots/harpy_urdf/harpy_params.toml.

Usage: python scripts/generate_urdf.py [--check]
  --check  exit 1 (and say so) when the committed URDF differs from what the parameters give.
"""

import argparse
import sys

from harpy_wbc.model.parameters import DEFAULT_URDF
from harpy_wbc.model.urdf_builder import build_urdf


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only compare, do not write")
    args = parser.parse_args()
    text = build_urdf()
    if args.check:
        if DEFAULT_URDF.read_text() != text:
            print(f"{DEFAULT_URDF} is out of date: run python scripts/generate_urdf.py", file=sys.stderr)
            return 1
        print(f"{DEFAULT_URDF} matches the parameter file")
        return 0
    DEFAULT_URDF.write_text(text)
    print(f"wrote {DEFAULT_URDF}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
