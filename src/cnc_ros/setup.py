from setuptools import find_packages, setup

package_name = "cnc_ros"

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
    description="The graph's vocabulary: topic contract (names, QoS, stamps, run id, exit codes), CDR encoders, node main and parameter helpers shared by every node of the CNC contouring emulator.",
    license="Apache-2.0",
)
