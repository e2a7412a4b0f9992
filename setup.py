"""Package discovery: every package under ``src/``, and ``generated/`` as
``formclosure.generated``, found rather than listed: a new subpackage cannot miss the wheel."""

from setuptools import find_packages, setup

GENERATED = ["formclosure." + p for p in find_packages(".", include=["generated", "generated.*"])]

setup(
    packages=find_packages("src") + GENERATED,
    package_dir={"": "src", "formclosure.generated": "generated"},
)
