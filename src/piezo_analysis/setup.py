# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
from setuptools import find_packages, setup

package_name = "piezo_analysis"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ["config/recorder.yaml", "config/unipolar.yaml"]),
        ("share/" + package_name + "/launch", ["launch/loop.launch.py"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "tqdm", "rosbags", "matplotlib", "statsmodels", "pyyaml"],
    zip_safe=True,
    maintainer="piezo_mpi maintainers",
    maintainer_email="maintainers@piezo-mpi.invalid",
    description="Offline tools: closed-loop simulation, recordings, experiments, diagnosis.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={"console_scripts": [
        "demo = piezo_analysis.demo:main",
        "recorder = piezo_analysis.recorder_node:main",
        "run_loop = piezo_analysis.run_loop:main",
        "experiment = piezo_analysis.experiment:main",
        "diagnose = piezo_analysis.diagnosis.cli:main",
        "blind = piezo_analysis.diagnosis.blind:main",
        "blind_real = piezo_analysis.diagnosis.blind_real:main",
    ]},
)
