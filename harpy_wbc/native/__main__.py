"""``python -m harpy_wbc.native``: compile the C++ whole-body tick (see :mod:`harpy_wbc.native`)."""

import sys

from harpy_wbc.native import NativeBuildError, build, library_path

if __name__ == "__main__":
    try:
        existed = library_path().is_file()
        path = build(verbose=True)
    except NativeBuildError as exc:
        print(f"harpy_wbc.native: {exc}", file=sys.stderr)
        sys.exit(1)
    print(f"C++ tick {'already built' if existed else 'built'}: {path}")
