# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
from setuptools import find_packages, setup

package_name = "piezo_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # The executables (their own scripts, not console_scripts: scripts/* say why).
        ("lib/" + package_name, ["scripts/run_loop", "scripts/demo", "scripts/paper_via_ros",
                                 "scripts/loop_process"]),
        ("share/" + package_name + "/launch", ["launch/loop.launch.py"]),
    ],
    install_requires=["setuptools", "numpy", "tqdm", "matplotlib", "pyyaml"],
    zip_safe=True,
    maintainer="piezo_mpi maintainers",
    maintainer_email="maintainers@piezo-mpi.invalid",
    description="Bring-up of the tracking loop: launch file, run_loop, demo, tracking report.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
)
