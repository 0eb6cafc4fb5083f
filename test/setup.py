# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
from setuptools import setup

package_name = "piezo_system_tests"

setup(
    name=package_name,
    version="0.1.0",
    packages=[],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="piezo_mpi maintainers",
    maintainer_email="maintainers@piezo-mpi.invalid",
    description="Workspace-level tests of the piezo MPI packages.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
)
