from glob import glob

from setuptools import find_packages, setup

package_name = "cnc_analysis"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=[package_name, package_name + ".*"]),
    package_data={
        package_name + ".model": ["presets/*.yaml"],
        package_name + ".live": ["schemas/*.json"],
    },  # the presets; the vendored Foxglove JSON schemas
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/presets", sorted(glob("cnc_analysis/model/presets/*.yaml"))),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="CNC contouring emulator maintainers",
    maintainer_email="maintainers@cnc-contouring.invalid",
    description="Contour error, ISO 230-4 circle metrics, batch simulation, bag recording and reports; the analysis node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "analysis = cnc_analysis.nodes.analysis:main",
            "replay = cnc_analysis.nodes.replay:main",
            "cnc-batch = cnc_analysis.cli.batch:batch_main",
            "cnc-study = cnc_analysis.cli.study:main",
            "cnc-analyze = cnc_analysis.cli.offline:analyze_main",
            "cnc-compare = cnc_analysis.cli.offline:compare_main",
            "cnc-advise = cnc_analysis.cli.advise:main",
            "cnc-preset = cnc_analysis.cli.preset:main",
        ],
    },
)
