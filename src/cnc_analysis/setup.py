from glob import glob

from setuptools import setup

package_name = "cnc_analysis"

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
    description="Contour error, ISO 230-4 circle metrics, batch simulation, bag recording and reports; the analysis node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            'analysis = cnc_analysis.analysis_node:main',
            'replay = cnc_analysis.replay_node:main',
            'cnc-batch = cnc_analysis.cli:batch_main',
            'cnc-study = cnc_analysis.study:main',
            'cnc-analyze = cnc_analysis.offline:analyze_main',
            'cnc-compare = cnc_analysis.offline:compare_main',
        ],
    },
)
