# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
from setuptools import find_packages, setup

package_name = "piezo_compensator"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # The executables (their own scripts, not console_scripts: scripts/* say why).
        ("lib/" + package_name, ["scripts/compensator"]),
        ("share/" + package_name + "/config", ["config/compensator.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="piezo_mpi maintainers",
    maintainer_email="maintainers@piezo-mpi.invalid",
    description="Feedforward compensator node: x = inverse MPI model of y_d every sample, weight swaps without "
                "a jump, databases of N_k samples.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
)
