"""Playable demo: `python run_demo.py` (see README)."""
import sys

if __name__ == "__main__":
    print("demo not built yet")
    sys.exit(0)
