from glob import glob

from setuptools import find_packages, setup

package_name = "bore_description"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["config/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("bore_description/config/*.yaml")),
        ("share/" + package_name + "/urdf", ["urdf/bore_propagator.urdf"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Bore propagator maintainers",
    maintainer_email="maintainers@bore-propagator.org",
    description="Robot description of the bore propagator: robot.yaml, RobotParams, the URDF generator.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["generate_urdf = bore_description.urdf:main"]},
)
