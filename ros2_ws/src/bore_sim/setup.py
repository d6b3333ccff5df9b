from setuptools import find_packages, setup

package_name = "bore_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["config/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ["bore_sim/config/plant.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Bore propagator maintainers",
    maintainer_email="maintainers@bore-propagator.org",
    description="Dynamics library, module simulations and PyBullet simulator of the bore propagator.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            # Alias of `ros2 run bore_bringup bringup` for one release.
            "bringup = bore_sim.bringup:main",
            "bench = bore_sim.bench:main",
            "lockstep_floor = bore_sim.lockstep_floor:main",
            "module_sim = bore_sim.module_sim:main",
            "dynamics_bench = bore_sim.dyn_bench:main",
            "simulator = bore_sim.simulator_node:main",
            "sim_bench = bore_sim.sim_bench:main",
            "sweep = bore_sim.sweep:main",
        ],
    },
)
