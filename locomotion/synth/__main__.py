"""`python -m locomotion.synth --out assets/`: regenerate the built-in clips."""
import argparse
import sys

from . import write_all


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m locomotion.synth", description=__doc__)
    p.add_argument("--out", default="assets", help="folder for NAME.bvh (default: assets)")
    args = p.parse_args(argv)
    for path in write_all(args.out):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
