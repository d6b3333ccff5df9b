from setuptools import find_packages, setup

package_name = "bore_common"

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
    description="What control and simulation of the bore propagator share: node toolkit, QoS, faults.",
    license="Apache-2.0",
)
