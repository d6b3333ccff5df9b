from glob import glob

from setuptools import find_packages, setup

package_name = "bore_control"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["config/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("bore_control/config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Bore propagator maintainers",
    maintainer_email="maintainers@bore-propagator.org",
    description="Control modules and gait state machine of the subsurface bore propagator.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "config_check = bore_control.config_check_node:main",
            "gait_state_machine = bore_control.gait_node:main",
            "anchor_controller = bore_control.anchor_node:main",
            "propulsion_controller = bore_control.propulsion_node:main",
            "drill_controller = bore_control.drill_node:main",
            "bore_estimator = bore_control.estimator_node:main",
            "bore_plan = bore_control.plan_node:main",
            "steering_controller = bore_control.steering_node:main",
        ],
    },
)
