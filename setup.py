"""Builds the extension quadmotion._quadmotion with the project's CMake for pip.

The CMake build tree defaults to ./build (the one `make build` uses, so an existing build is
reused incrementally); QUADMOTION_CMAKE_BUILD_DIR names another. The extension is built for
the Python that runs pip (Python3_EXECUTABLE = sys.executable).
"""
import os
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = os.path.dirname(os.path.abspath(__file__))


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build_dir = os.environ.get("QUADMOTION_CMAKE_BUILD_DIR", os.path.join(HERE, "build"))
        gen = ["-G", "Ninja"] if shutil.which("ninja") else []
        if not os.path.exists(os.path.join(build_dir, "CMakeCache.txt")):
            subprocess.check_call(["cmake", "-S", HERE, "-B", build_dir, *gen, "-DCMAKE_BUILD_TYPE=Release",
                                   f"-DPython3_EXECUTABLE={sys.executable}"])
        else:
            # An existing tree keeps its interpreter when it is this one (a venv's python is a
            # link to it); another interpreter needs its own tree.
            cached = ""
            with open(os.path.join(build_dir, "CMakeCache.txt")) as f:
                for line in f:
                    if line.startswith("Python3_EXECUTABLE:"):
                        cached = line.split("=", 1)[1].strip()
            if cached and os.path.realpath(cached) != os.path.realpath(sys.executable):
                raise RuntimeError(f"quadmotion: {build_dir} is configured for {cached}, not {sys.executable}; "
                                   "set QUADMOTION_CMAKE_BUILD_DIR to another folder")
        subprocess.check_call(["cmake", "--build", build_dir, "--target", "_quadmotion", "-j", str(os.cpu_count() or 2)])
        built = os.path.join(build_dir, "python", "quadmotion", os.path.basename(self.get_ext_fullpath(ext.name)))
        if not os.path.exists(built):
            raise RuntimeError(f"quadmotion: the CMake build did not produce {built}")
        dest = self.get_ext_fullpath(ext.name)
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        shutil.copyfile(built, dest)


setup(ext_modules=[Extension("quadmotion._quadmotion", sources=[])], cmdclass={"build_ext": CMakeBuild})
