"""Playable demo: `python run_demo.py` opens a window (keys: H in the window), or with no
display renders the default tour headless and prints the files it wrote.
`python run_demo.py --headless --script SCRIPT.json --out OUT.mp4|OUT.gif [--size WxH] [--fps N]
[--json]` renders a scripted run offscreen (MP4 or GIF + PNG contact sheet). See
locomotion/app/launch.py."""
import os
import sys

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

if __name__ == "__main__":
    from locomotion.app.launch import main
    sys.exit(main())
