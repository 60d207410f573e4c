"""One module per CLI command: `add_arguments(parser)` and `run(args) -> int`."""
import json
import sys


def print_json(obj):
    json.dump(obj, sys.stdout, separators=(", ", ": "))
    sys.stdout.write("\n")
