# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
from setuptools import find_packages, setup

package_name = "piezo_diagnosis"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "statsmodels", "matplotlib", "pyyaml", "tqdm", "dask",
                      "distributed"],
    zip_safe=True,
    maintainer="piezo_mpi maintainers",
    maintainer_email="maintainers@piezo-mpi.invalid",
    description="ROS-free mismatch diagnosis of piezo stage recordings, its CLI and blind studies.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={"console_scripts": [
        "diagnose = piezo_diagnosis.cli:main",
        "blind = piezo_diagnosis.studies.blind:main",
        "blind_real = piezo_diagnosis.studies.blind_real:main",
        "blind_multi = piezo_diagnosis.studies.blind_multi:main",
        "blind_pair = piezo_diagnosis.studies.blind_pair:main",
        "blind_matrix = piezo_diagnosis.studies.blind_matrix:main",
    ]},
)
