# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""``python -m piezo_diagnosis --real REC [--sim SIM] --out DIR``: the diagnose command without ROS."""
import sys

from .cli import main

sys.exit(main())
