"""Builds the extension hec._core with the project's CMake (the same build as `make python`).

    pip install --no-build-isolation .              # configures and builds in setuptools' temp dir
    HEC_BUILD_DIR=build pip install --no-build-isolation .   # reuses a configured build tree

CMake 3.28+ and Ninja are taken from cmake/tools (installed by `make setup`) when present, else
from PATH; the compiler is clang++-19, as for the rest of the project (docs/library.md).
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
BUILD_DIR = os.environ.get("HEC_BUILD_DIR")
# setuptools' own files (build/lib..., hec.egg-info) go below the CMake build, not into the tree.
SETUPTOOLS_DIR = Path(BUILD_DIR or ROOT / "build").resolve() / "setuptools"


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        env = dict(os.environ)
        tools = ROOT / "cmake" / "tools" / "node_modules" / ".bin"
        if tools.is_dir():
            env["PATH"] = f"{tools}{os.pathsep}{env.get('PATH', '')}"
        cmake = shutil.which("cmake", path=env["PATH"])
        if cmake is None:
            sys.exit("hec: CMake 3.28 or later is needed: run `make setup` in the source tree first")
        build = Path(BUILD_DIR).resolve() if BUILD_DIR else Path(self.build_temp).resolve() / "cmake"
        if not (build / "build.ninja").exists():
            subprocess.run([cmake, "-S", str(ROOT), "-B", str(build), "-G", "Ninja", "-DCMAKE_CXX_COMPILER=clang++-19",
                            "-DCMAKE_BUILD_TYPE=Release", f"-DPython3_EXECUTABLE={sys.executable}"],
                           check=True, env=env)
        subprocess.run([cmake, "--build", str(build), "--target", "hec_python"], check=True, env=env)
        built = sorted((build / "python" / "hec").glob("_core*.so"))
        if not built:
            sys.exit(f"hec: the build in {build} made no extension hec/_core*.so")
        target = Path(self.get_ext_fullpath(ext.name))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(built[0], target)


SETUPTOOLS_DIR.mkdir(parents=True, exist_ok=True)
setup(
    packages=["hec"],
    package_dir={"hec": "python/hec"},
    ext_modules=[CMakeExtension("hec._core")],
    cmdclass={"build_ext": CMakeBuild},
    options={"build": {"build_base": str(SETUPTOOLS_DIR)}, "egg_info": {"egg_base": str(SETUPTOOLS_DIR)}},
    zip_safe=False,
)
