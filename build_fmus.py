"""Build the FMUs of fmu_src/ into dist/ and validate them (the same code as ``ehsm build``).

    python build_fmus.py [--out DIR] [--only NAME ...]
"""
import sys

from ehsm.build import main

if __name__ == "__main__":
    sys.exit(main())
