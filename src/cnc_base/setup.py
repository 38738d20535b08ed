from setuptools import find_packages, setup

package_name = "cnc_base"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=[package_name, package_name + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="CNC contouring emulator maintainers",
    maintainer_email="maintainers@cnc-contouring.invalid",
    description="The vocabulary every package of the CNC contouring emulator shares, cores and nodes alike: the axes, units, number checks, timing modes, exit statuses, JSON of results. Pure Python.",
    license="Apache-2.0",
)
