"""Build the FMUs of fmu_src/ into dist/ and validate them (the same code as ``ehsm build``).

    python build_fmus.py [--fmi 3] [--out DIR] [--only NAME ...]     (--fmi 3: the FMI 3.0 variants into dist/fmi3/)
"""
import sys

from ehsm_build.build import main

if __name__ == "__main__":
    sys.exit(main())
