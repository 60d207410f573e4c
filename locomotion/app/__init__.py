"""The playable demo: pygame window and input (demo, input), demo modes (modes/) and headless
scripted output (headless). `python run_demo.py` starts it."""
