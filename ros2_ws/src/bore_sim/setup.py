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
    description="Dynamics library and PyBullet simulator of the bore propagator.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "lockstep_floor = bore_sim.lockstep_floor:main",
            "simulator = bore_sim.simulator_node:main",
        ],
    },
)
