# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
from setuptools import find_packages, setup

package_name = "trajectory_planner"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # The executables (their own scripts, not console_scripts: scripts/* say why).
        ("lib/" + package_name, ["scripts/planner"]),
        ("share/" + package_name + "/config", ["config/planner.yaml", "config/set_a.yaml", "config/set_b.yaml",
                                                 "config/set_a_unipolar.yaml", "config/set_b_unipolar.yaml",
                                                 "config/set_xyz.yaml", "config/scan_raster.yaml",
                                                 "config/scan_lissajous.yaml", "config/scan_spiral.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="piezo_mpi maintainers",
    maintainer_email="maintainers@piezo-mpi.invalid",
    description="Pick-and-place trajectory planner: quintic moves between final states with dwells (paper "
                "Sec. 5.2), published in indexed chunks.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
)
