from glob import glob

from setuptools import setup

package_name = "cnc_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name],
    package_data={package_name: ["programs/*.ngc", "programs/*.dxf", "foxglove/*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        (
            "share/" + package_name + "/programs",
            sorted(glob("cnc_bringup/programs/*.ngc") + glob("cnc_bringup/programs/*.dxf")),
        ),
        ("share/" + package_name + "/foxglove", sorted(glob("cnc_bringup/foxglove/*.json"))),
        ("share/" + package_name + "/launch", sorted(glob("launch/*.launch.py"))),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="CNC contouring emulator maintainers",
    maintainer_email="maintainers@cnc-contouring.invalid",
    description="Machine presets, sample programs and the graph runner (cnc-sim) of the CNC contouring emulator.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "cnc-sim = cnc_bringup.entry:sim",
            "cnc-replay = cnc_bringup.entry:replay",
            "servo = cnc_bringup.servo:main",
        ],
    },
)
