"""The one build step pyproject.toml cannot declare: the built-in clips live in the top-level
assets/ (where `python -m locomotion.synth --out assets/` writes them, with their sidecars)
and are copied into the package as locomotion/assets/ when a wheel is built, so an installed
package carries them.
An editable install reads assets/ in place (see `locomotion.library.ASSETS`)."""
import pathlib
import shutil

from setuptools import setup
from setuptools.command.build_py import build_py

ASSETS = pathlib.Path(__file__).resolve().parent / "assets"


class BuildWithAssets(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        target = pathlib.Path(self.build_lib) / "locomotion" / "assets"
        target.mkdir(parents=True, exist_ok=True)
        for f in sorted(ASSETS.glob("*.bvh")) + sorted(ASSETS.glob("*.clip.json")):
            shutil.copyfile(f, target / f.name)


setup(cmdclass={"build_py": BuildWithAssets})
