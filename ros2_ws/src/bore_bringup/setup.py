from setuptools import find_packages, setup

package_name = "bore_bringup"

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
    description="Launch-less bringup of the bore propagator graph, supervisor, runner, report.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "bringup = bore_bringup.bringup:main",
        ],
    },
)
