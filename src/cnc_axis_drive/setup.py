from setuptools import setup

package_name = "cnc_axis_drive"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="CNC contouring emulator maintainers",
    maintainer_email="maintainers@cnc-contouring.invalid",
    description="DC servo feed-drive model (position controller, DAC, amplifier, motor, screw, encoder); the axis_drive node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "axis_drive = cnc_axis_drive.axis_drive_node:main",
        ],
    },
)
