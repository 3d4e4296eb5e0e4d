"""Packaging for WTSJ-on-Spark: the ``wtsj_core`` and ``jobs`` packages and the ``wtsj`` CLI."""
from pathlib import Path

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent

# Runtime dependencies, pinned; tasks.py installs requirements.txt (the same pins plus test tools).
INSTALL_REQUIRES = [
    "numpy==2.4.6",
    "numba==0.68.1",
    "llvmlite==0.50.0",
    "matplotlib==3.11.2",
    "pyspark==4.1.1",
    "delta-spark==4.1.0",
    "pyarrow==26.0.1",
    "pandas==2.3.3",
    "deltalake==1.7.0",
    "boto3==1.45.1",
    "Jinja2==3.1.6",
    "MarkupSafe==3.0.4",
    "scipy==1.17.1",
]
# Used by the tests and the README's query examples, not by the package.
EXTRAS_REQUIRE = {"test": ["pytest==9.2.0", "hypothesis==6.173.2", "duckdb==2.0.1", "nbclient==0.11.0",
                           "ipykernel==7.4.0", "bvhio==1.5.4", "networkx==3.6.1", "moto[server]==5.2.7",
                           "selenium==4.50.0"]}



class BuildWithDefaultConfig(build_py):
    """Ship ``conf/default.toml`` inside the package as ``jobs/runtime/default.toml`` (read outside a checkout)."""

    def run(self):
        super().run()
        target = Path(self.build_lib) / "jobs" / "runtime" / "default.toml"
        target.parent.mkdir(parents=True, exist_ok=True)
        self.copy_file(str(HERE / "conf" / "default.toml"), str(target))


setup(
    name="wtsj-on-spark",
    version="0.1.0",
    description="Warping time series join (l-epsilon-join) of motion capture libraries on Spark",
    long_description=(HERE / "README.md").read_text(encoding="utf-8"),
    long_description_content_type="text/markdown",
    python_requires=">=3.11,<3.12",
    packages=find_packages(include=["wtsj_core", "wtsj_core.*", "jobs", "jobs.*"]),
    package_data={"jobs.runtime": ["log4j2.properties"],
                  "jobs.report": ["templates/*.html", "static/*.js", "static/*.css"]},
    install_requires=INSTALL_REQUIRES,
    extras_require=EXTRAS_REQUIRE,
    entry_points={"console_scripts": ["wtsj=jobs.cli:run"]},
    cmdclass={"build_py": BuildWithDefaultConfig},
)
