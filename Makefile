# Piezo MPI workspace. Every target sets itself up on a bare machine (Python 3.11, git,
# make, cmake, g++): it makes .venv from requirements.lock, patches the ROS wheels' CMake
# exports, and builds with colcon. A second run reuses all of it.
SHELL       := /bin/bash
PYTHON      ?= python3.11
VENV        := .venv
VENV_STAMP  := $(VENV)/.piezo-installed
IN_ENV      := tools/in_env
BASE_PATHS  := --base-paths src test
BUILD_STAMP := build/.piezo-built
SOURCES     := $(shell find src test -type f \( -name '*.py' -o -name '*.msg' -o -name 'package.xml' \
                 -o -name 'CMakeLists.txt' -o -name 'setup.cfg' -o -name '*.yaml' \) 2>/dev/null)

.PHONY: all venv build test demo bench load three-axes scans paths scale-out ten-khz blind blind-other blind-imperfect blind-real blind-multi blind-pair blind-matrix blind-proxy diagnose-real verify-ros2 interrupts lock clean distclean
all: build

venv: $(VENV_STAMP)
$(VENV_STAMP): requirements.lock tools/patch_ros_cmake.py
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --disable-pip-version-check -q -r requirements.lock
	$(VENV)/bin/python tools/patch_ros_cmake.py
	@touch $(VENV)/COLCON_IGNORE $@

build: $(BUILD_STAMP)
$(BUILD_STAMP): $(VENV_STAMP) $(SOURCES) colcon.meta
	$(IN_ENV) colcon build --symlink-install $(BASE_PATHS) --event-handlers console_cohesion- summary+
	@touch $@

# colcon test over every package (src/* and test/); fails on any failing test or on
# zero tests run, and prints one "N passed, N failed, N skipped" line at the end.
test: build
	@rm -rf build/*/pytest.xml build/*/test_results
	$(IN_ENV) colcon test $(BASE_PATHS) --return-code-on-test-failure \
	    --event-handlers console_direct+ --pytest-args -q ; rc=$$?; \
	$(IN_ENV) colcon test-result --all --verbose >/dev/null; \
	$(IN_ENV) python tools/test_summary.py build || rc=1; exit $$rc

AXES ?= x
demo: build
	$(IN_ENV) ros2 run piezo_bringup demo --axes $(AXES)

# Benchmarks (not part of make test): writes bench/results.json and BENCHMARKS.md, which opens
# with issue 17's targets, met or not. The 10 kHz loop and the scale-out are items of it; the
# load test and the three-axis load have their own targets (make load, make three-axes).
BENCH_STAMP := $(VENV)/.piezo-bench-installed
$(BENCH_STAMP): $(VENV_STAMP) requirements-bench.lock
	$(VENV)/bin/python -m pip install --disable-pip-version-check -q -r requirements-bench.lock
	@touch $@
bench: build $(BENCH_STAMP)
	$(IN_ENV) python bench/run.py

# The loop at 10 kHz in real time, 60 s, chunks of 100 (and of 200), and 1 kHz in chunks of 200 (and
# of 10): item 8 of make bench, about 2.5 min (5 min with all four runs).
ten-khz: build
	$(IN_ENV) python bench/ten_khz.py --all

# The blind study serially, on one and on two local Dask workers: same results? speed-up?
# (item 9 of make bench, with 4 cases; about 5 min with the default 6)
scale-out: build
	$(IN_ENV) python bench/scale_out.py

# The paths over ROS: the tie-to-decision path (issue 28: a tie under one drive, the designed
# experiment run open loop, both recordings diagnosed together; its parts are in make test) and
# diagnose-then-compensate (issue 30, also in make test), its figure in out/paths (about 2 min).
paths: build
	mkdir -p out/paths
	cd test && PIEZO_FIGURES=$(CURDIR)/out/paths ../$(IN_ENV) python -m pytest -q -s -p no:cacheprovider \
		path_tie_to_decision.py test_diagnose_then_compensate.py

# Raster scans at 10, 50, 100 lines/s on stages with a delay, an amplifier low-pass and a
# resonance: uncompensated, MPI alone, MPI + dynamics with preview (issue 30; about 1 min).
scans: build
	$(IN_ENV) python -m piezo_experiments.scan_study --out out/scans

# Three axes at once: loss per axis, latency, CPU per process, the highest lossless rate
# factor (not in make bench; about 3 min).
three-axes: build
	$(IN_ENV) python bench/three_axes.py

# The loop in real time beside 0, 2, 4 and 5 busy processes (not in make bench; about 5 min).
load: build
	$(IN_ENV) python bench/load.py

# The project with the real ros2cli and launch (docs/ros.md); says so and does nothing where
# only the minimal stand-in is installed.
verify-ros2: build
	$(IN_ENV) python tools/verify_ros2.py

# Ctrl-C at random moments of run_loop (and of ros2 launch where the real launch is installed),
# INTERRUPTS trials of each kind, every third beside two busy processes (make test runs 4): about
# 10 s a trial.
INTERRUPTS ?= 24
interrupts: build
	cd test && PIEZO_INTERRUPTS=$(INTERRUPTS) ../$(IN_ENV) python -m pytest -q -s -p no:cacheprovider test_interrupts.py

REAL_CSV ?= ../shared/data/smarthysteresis_150V_1Hz/piezo_150V_1Hz.csv

# Blind studies of the mismatch diagnosis (docs/diagnosis.md): the project's own stage
# family as the simulation, another simulator (Bouc-Wen fitted to the drive), and effects
# concealed in the real recording (needs ../shared/data). About 5.5, 2 and 1.5 min on 2 cores.
# They run on Dask distributed: JOBS local workers, or the running scheduler SCHEDULER names
# (make blind SCHEDULER=tcp://host:8786; docs/diagnosis.md, "Scale-out").
BLIND_CASES ?= 72
JOBS        ?= 2
SCHEDULER   ?=
SCALE_OUT   := $(if $(SCHEDULER),--scheduler $(SCHEDULER),--jobs $(JOBS))
blind: build
	$(IN_ENV) ros2 run piezo_diagnosis blind --cases $(BLIND_CASES) --seed 0 $(SCALE_OUT) --out out/blind
blind-other: build
	$(IN_ENV) ros2 run piezo_diagnosis blind --cases 36 --seed 0 --simulator other $(SCALE_OUT) --out out/blind-other
# The own-family study with the simulation 5-30 % off in every stage parameter (nothing else
# missing in the none cases: they must stay silent).
blind-imperfect: build
	$(IN_ENV) ros2 run piezo_diagnosis blind --cases 36 --seed 0 --mismatch 0.05,0.3 $(SCALE_OUT) \
	    --out out/blind-imperfect
# The own-family study again where the first report is a tie: the report's next_experiment.csv
# run on the same hidden stage and simulation, both recordings diagnosed together (issue 28).
blind-multi: build
	$(IN_ENV) ros2 run piezo_diagnosis blind_multi --cases $(BLIND_CASES) --seed 0 $(SCALE_OUT) --out out/blind-multi
# The shared recording as the simulation, a repeat-like copy of it (fresh noise of the recorded
# kind) with a fractional lag, a drift or a saturation concealed as the real run, and copies
# alone as the no-effect cases (issue 28; about 3 min).
blind-pair: build
	$(IN_ENV) ros2 run piezo_diagnosis blind_pair --recording $(REAL_CSV) --cases 24 --seed 0 $(SCALE_OUT) \
	    --out out/blind-pair
# The recovery matrix: every effect crossed with drive families (sines, triangles, quintic
# moves, steps with dwells, multisines), 1 and 10 kHz, 2 and 8 mV of noise; the effects written
# with scipy's filters, not the stage's code (200 cells, about 25 min on 2 cores).
blind-matrix: build
	$(IN_ENV) ros2 run piezo_diagnosis blind_matrix --seed 0 $(SCALE_OUT) --out out/blind-matrix
blind-real: build
	$(IN_ENV) ros2 run piezo_diagnosis blind_real --recording $(REAL_CSV) --cases 21 --seed 0 $(SCALE_OUT) \
	    --out out/blind-real
# The semi-real study on Bouc-Wen recordings of the kinds issue 12 lists (other drives than
# the shared sine; simulations, not real hardware): about 7 min.
blind-proxy: build
	$(IN_ENV) python bench/blind_proxy.py --jobs $(JOBS) --out out/blind-proxy


# The diagnosis of the real recording (needs ../shared/data beside the clone): out/diagnose_real.
diagnose-real: build
	$(IN_ENV) ros2 run piezo_diagnosis diagnose --real $(REAL_CSV) --out out/diagnose_real

# Re-resolve requirements.in into requirements.lock in a throw-away venv.
lock:
	rm -rf /tmp/piezo-lock-venv && $(PYTHON) -m venv /tmp/piezo-lock-venv
	/tmp/piezo-lock-venv/bin/pip install -q -r requirements.in
	/tmp/piezo-lock-venv/bin/python tools/freeze_lock.py > requirements.lock

clean:
	rm -rf build install log
distclean: clean
	rm -rf $(VENV)
