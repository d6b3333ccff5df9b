from setuptools import find_packages, setup

package_name = "bore_tools"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Bore propagator maintainers",
    maintainer_email="maintainers@bore-propagator.org",
    description="Tools over the bore propagator's missions and models: module simulations, benchmarks, "
    "parameter studies on Dask, acceptance grids and switch effects.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "bench = bore_tools.bench:main",
            "module_sim = bore_tools.module_sim:main",
            "dynamics_bench = bore_tools.dyn_bench:main",
            "sim_bench = bore_tools.sim_bench:main",
            "sweep = bore_tools.sweep.cli:main",
        ],
    },
)
