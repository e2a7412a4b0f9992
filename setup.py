"""Package discovery and the compiled core.

Every package under ``src/``, and ``generated/`` as ``formclosure.generated``, found rather
than listed: a new subpackage cannot miss the wheel.  Every ``.pyx`` module under ``src/`` is
an extension (Cython, C), built with the generated C kernels (``generated/c/*.h``) on its
include path; nothing but a C compiler is needed beyond the build requirements that pip
installs (``pyproject.toml``).
"""

import os
import shutil
import subprocess
import sysconfig
import tempfile
from pathlib import Path

from setuptools import Extension, find_packages, setup
from setuptools.command.build_ext import build_ext

GENERATED = ["formclosure." + p for p in find_packages(".", include=["generated", "generated.*"])]
ROOT = Path(__file__).resolve().parent


def openmp_flags(cc: str) -> list[str]:
    """``-fopenmp`` when the compiler takes it (the search's rounds on several threads);
    otherwise the core is built for one thread, and says so."""
    with tempfile.TemporaryDirectory() as folder:
        probe = Path(folder, "probe.c")
        probe.write_text("#include <omp.h>\nint main(void) { return omp_get_max_threads() < 1; }\n")
        done = subprocess.run(
            [cc, "-fopenmp", str(probe), "-o", str(Path(folder, "probe"))],
            capture_output=True,
            check=False,
        )
    if done.returncode == 0:
        return ["-fopenmp"]
    print(f"formclosure: {cc} does not build OpenMP; the search will run on one thread")
    return []


def extensions() -> list[Extension]:
    try:
        from Cython.Build import cythonize
    except ImportError as error:  # pip installs Cython for the build (build isolation)
        raise SystemExit(
            "formclosure's compiled core needs Cython to build: pip install . installs it "
            "(build isolation); with --no-build-isolation, pip install cython first"
        ) from error
    cc = (os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc").split()[0]
    if not shutil.which(cc):
        raise SystemExit(
            f"formclosure's compiled core needs a C compiler: {cc!r} was not found "
            "(install gcc or clang, or set CC)"
        )
    openmp = openmp_flags(cc)
    modules = []
    for pyx in sorted((ROOT / "src").rglob("*.pyx")):
        rel = pyx.relative_to(ROOT / "src").with_suffix("")
        modules.append(
            Extension(
                ".".join(rel.parts),
                [str(pyx.relative_to(ROOT))],
                include_dirs=["generated/c"],
                # no fused multiply-adds: the kernels round as their NumPy references do
                extra_compile_args=["-O3", "-ffp-contract=off", *openmp],
                extra_link_args=openmp,
            )
        )
    # (the C that Cython writes goes to build/, not beside the sources)
    return cythonize(
        modules,
        language_level=3,
        quiet=True,
        build_dir="build/cython",
        include_path=["src"],
        nthreads=os.cpu_count() or 1,
    )


class ParallelBuildExt(build_ext):
    """The extensions compiled in parallel, one per core (unless ``-j`` says otherwise)."""

    def finalize_options(self) -> None:
        super().finalize_options()
        if not self.parallel:
            self.parallel = os.cpu_count() or 1


setup(
    cmdclass={"build_ext": ParallelBuildExt},
    packages=find_packages("src") + GENERATED,
    package_dir={"": "src", "formclosure.generated": "generated"},
    ext_modules=extensions(),
)
