from setuptools import find_packages, setup

package_name = "cnc_interp"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=[package_name, package_name + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "ruckig", "ezdxf", "shapely"],
    zip_safe=False,
    maintainer="CNC contouring emulator maintainers",
    maintainer_email="maintainers@cnc-contouring.invalid",
    description="Program geometry, G-code and DXF reading and reference-word interpolation for the CNC contouring emulator; the interpolator node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "interpolator = cnc_interp.node.interpolator_node:main",
            "cnc-gcode = cnc_interp.drawing.options:gcode_main",
        ],
    },
)
