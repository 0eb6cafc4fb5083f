# Enter the workspace environment in an interactive shell:   source env.sh
#
# Activates .venv (ROS 2 Jazzy from PyPI wheels, made by `make venv`), puts the venv on
# AMENT_PREFIX_PATH (rosidl needs it), keeps DDS discovery on loopback, and sources the
# colcon overlay in install/ when it has been built (`make build`).
#
# `ros2 run PKG EXE [args]`: ros2cli is not installable from PyPI, so when no `ros2`
# command exists yet, tools/pip-ros2 is put on PATH. It is a minimal stand-in for this
# pip environment only; on a full ROS 2 Jazzy install the real `ros2` is found first and
# nothing here shadows it.
_piezo_ws="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
if [ ! -x "$_piezo_ws/.venv/bin/python" ]; then
    echo "env.sh: no .venv yet; run 'make venv' (or 'make test' / 'make demo') first" >&2
    return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$_piezo_ws/.venv/bin/activate"
case ":${AMENT_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# Single-threaded BLAS and OpenMP (proxsuite links libgomp): the matrices are small
# (32 x 32, 4000 x 32), five processes share two cores, and multithreaded OpenBLAS/OpenMP
# round differently with the thread count and under load, which made runs with the
# ill-conditioned N_t = 1 identification differ from run to run.
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
if [ -f "$_piezo_ws/install/setup.bash" ]; then
    # The venv prefix has no local_setup.*; colcon's notice about it is harmless.
    # shellcheck disable=SC1091
    source "$_piezo_ws/install/setup.bash" 2> >(grep -v "local_setup" >&2)
fi
if ! command -v ros2 >/dev/null 2>&1; then
    export PATH="$_piezo_ws/tools/pip-ros2:$PATH"
fi
unset _piezo_ws
