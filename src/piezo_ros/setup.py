# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
from setuptools import find_packages, setup

package_name = "piezo_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ["config/model.yaml", "config/unipolar.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="piezo_mpi maintainers",
    maintainer_email="maintainers@piezo-mpi.invalid",
    description="ROS 2 glue of the piezo nodes: QoS, message conversion, parameters, readiness, diagnostics.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
)
