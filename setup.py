"""Build of crocoddyl-cqdc: the C++ core compiled against the pinned wheels.

The extension links to the libraries shipped by the cmeel wheels (pin,
crocoddyl, coal, eigenpy, cmeel-boost) and finds them at run time through an
rpath relative to site-packages; `import crocoddyl_cqdc` imports pinocchio
and crocoddyl first, which registers the Boost.Python converters it uses.
"""

from __future__ import annotations

import os
import sys
import sysconfig
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from setuptools import Extension, find_packages, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
# The ABI-coupled stack is pinned once, in pyproject.toml's build requirements
# (the build needs it before this file runs); the same pins are required at run time.
_ABI_STACK = ("cmeel-boost", "cmeel-eigen", "eigenpy", "coal", "pin", "crocoddyl")
with open(ROOT / "pyproject.toml", "rb") as _file:
    _BUILD_REQUIRES = tomllib.load(_file)["build-system"]["requires"]
STACK = [req for req in _BUILD_REQUIRES if req.split("==")[0] in _ABI_STACK]
if len(STACK) != len(_ABI_STACK):
    raise RuntimeError(f"pyproject.toml must pin each of {_ABI_STACK} exactly, found {STACK}")


def cmeel_prefix() -> Path:
    """The cmeel prefix of the environment that builds (pip's or the venv)."""
    candidates = [sysconfig.get_paths()["platlib"], sysconfig.get_paths()["purelib"], *sys.path]
    for entry in candidates:
        prefix = Path(entry) / "cmeel.prefix"
        if (prefix / "include" / "crocoddyl").is_dir() and (prefix / "include" / "eigen3").is_dir():
            return prefix
    raise RuntimeError(
        "crocoddyl-cqdc: no cmeel prefix with crocoddyl and eigen headers found; "
        "install the build requirements: " + " ".join(STACK)
    )


class ParallelBuildExt(build_ext):
    """Compiles the translation units in parallel (they are independent); an in-place
    rebuild skips a unit whose object is newer than it and than every project header
    (``--force`` compiles all)."""

    def build_extension(self, ext: Extension) -> None:
        jobs = int(os.environ.get("CQDC_BUILD_JOBS", os.cpu_count() or 1))
        compiler = self.compiler
        original = compiler.compile
        headers = max((h.stat().st_mtime for h in (ROOT / "cpp").rglob("*.hpp")), default=0.0)

        def compile_parallel(sources, output_dir=None, macros=None, include_dirs=None,
                             debug=0, extra_preargs=None, extra_postargs=None, depends=None):
            def one(source: str) -> list[str]:
                obj = Path(compiler.object_filenames([source], output_dir=output_dir)[0])
                if (not self.force and obj.exists()
                        and obj.stat().st_mtime > max(Path(source).stat().st_mtime, headers)):
                    return [str(obj)]
                return original([source], output_dir, macros, include_dirs, debug,
                                extra_preargs, extra_postargs, depends)

            with ThreadPoolExecutor(max_workers=jobs) as pool:
                return [obj for objs in pool.map(one, sources) for obj in objs]

        compiler.compile = compile_parallel
        try:
            super().build_extension(ext)
        finally:
            compiler.compile = original


def extension() -> Extension:
    import numpy

    prefix = cmeel_prefix()
    sources = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "cpp" / "src").glob("*.cpp"))
    sources += sorted(str(p.relative_to(ROOT)) for p in (ROOT / "cpp" / "python").glob("*.cpp"))
    py = f"{sys.version_info.major}{sys.version_info.minor}"
    return Extension(
        "crocoddyl_cqdc._core",
        sources=sources,
        include_dirs=[
            str(ROOT / "cpp" / "include"),
            str(prefix / "include"),
            str(prefix / "include" / "eigen3"),
            numpy.get_include(),
        ],
        library_dirs=[str(prefix / "lib")],
        libraries=[
            "crocoddyl",
            "pinocchio_collision",
            "pinocchio_default",
            "coal",
            "eigenpy",
            f"boost_python{py}",
            "boost_filesystem",
            "boost_serialization",
        ],
        define_macros=[
            # The definitions the wheels' CMake targets export.
            ("PINOCCHIO_ENABLE_COMPATIBILITY_WITH_VERSION_2", None),
            ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None),
            ("PINOCCHIO_WITH_COLLISION", None),
            ("PINOCCHIO_WITH_HPP_FCL", None),
            ("COAL_BACKWARD_COMPATIBILITY_WITH_HPP_FCL", None),
            ("COAL_HAS_OCTOMAP", None),
            ("COAL_HAVE_OCTOMAP", None),
            ("OCTOMAP_MAJOR_VERSION", "1"),
            ("OCTOMAP_MINOR_VERSION", "10"),
            ("OCTOMAP_PATCH_VERSION", "0"),
            ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
            ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
            ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
            ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
            ("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION"),
            # Nodes already run in parallel (Crocoddyl's OpenMP loop): keep
            # Eigen's own products single-threaded.
            ("EIGEN_DONT_PARALLELIZE", None),
        ],
        extra_compile_args=["-std=c++17", "-O2", "-fopenmp", "-Wno-deprecated-declarations",
                            "-Wno-unused-local-typedefs", "-Wno-class-memaccess"],
        # crocoddyl_cqdc/_core.so -> site-packages/cmeel.prefix/lib
        extra_link_args=["-fopenmp", "-Wl,-rpath,$ORIGIN/../cmeel.prefix/lib"],
        language="c++",
    )


setup(
    name="crocoddyl-cqdc",
    version="0.1.0",
    description="Contact-implicit MPC for dexterous in-hand manipulation: the CQDC "
    "model as a C++ Crocoddyl action model",
    license="BSD-3-Clause",
    python_requires=">=3.11",
    packages=find_packages(include=["crocoddyl_cqdc", "crocoddyl_cqdc.*"]),
    # The scene files and their meshes: the package's systems and the demos' objects.
    package_data={"crocoddyl_cqdc": ["scenes/*.toml", "scenes/meshes/*.obj"]},
    ext_modules=[extension()],
    cmdclass={"build_ext": ParallelBuildExt},
    entry_points={"console_scripts": ["cqdc = crocoddyl_cqdc.cli.command:main"]},
    install_requires=[
        *STACK,
        "numpy>=2,<3",
        "example-robot-data==5.0.0",
        "matplotlib>=3.8",
        "meshcat==0.3.2",
        "pybullet==3.2.7",
        "threadpoolctl>=3.1",
        "tqdm>=4.66",
    ],
    extras_require={
        # CI installs "test": the MuJoCo and Drake plants' tests run there too.
        "test": ["pytest>=8", "clarabel>=0.9", "scipy>=1.11", "mujoco>=3.1,<5", "drake>=1.40,<2"],
        "ray": ["ray>=2.9,<2.59"],
        "mujoco": ["mujoco>=3.1,<5"],
        "drake": ["drake>=1.40,<2"],
        "calibration": ["scipy>=1.11"],
    },
)
