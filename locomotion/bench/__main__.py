"""`python -m locomotion.bench <name> [--json] [--quick]`: run one benchmark, print its figures."""
import argparse
import importlib
import sys

from . import BENCHMARKS


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m locomotion.bench",
                                     description="Benchmarks that print figures.")
    parser.add_argument("name", choices=sorted(BENCHMARKS), help="; ".join(
        f"{k}: {h}" for k, h in sorted(BENCHMARKS.items())))
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="fewer repeats (smoke test, noisy figures)")
    args = parser.parse_args(argv)
    obj, lines = importlib.import_module(f".{args.name}", __package__).run(args.quick)
    if args.json:
        from ..commands import print_json
        print_json(obj)
    else:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
