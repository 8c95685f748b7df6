#!/usr/bin/env bash
# Side-by-side benchmarks of perimo and its peers (issue 7), one command:
#   1. a virtual environment in .venv-bench (kept between runs; gitignored
#      by /.venv*): maturin, numpy, scipy (pydmps' imitate_path needs it),
#      pytransform3d (movement_primitives imports it), pydmps 0.2,
#      movement-primitives 0.9.1 and mujoco 4.0.0 from PyPI;
#   2. perimo itself: `pip install --no-build-isolation .` with that
#      maturin (CARGO_TARGET_DIR shared with cargo, as scripts/python-test);
#   3. the Rust figures: `cargo bench` of dmp_step and of the simulator step
#      (short criterion times), skipped with PEERS_SKIP_CARGO=1 (then the
#      last estimates in target/criterion are used);
#   4. benches/peers/dmp_peers.py and mujoco_lwr4.py (JSON in
#      target/peers/), then table.py prints the table (also written to
#      target/peers/table.md).
# Environment: PEERS_REPEATS (default 5), PEERS_SIM_STEPS (default 5000),
# PEERS_CLOCK (wall, the default, or cpu: the Python side's timings in this
# process's CPU time, which a loaded machine's waiting leaves out),
# PYTHON (the interpreter that makes the venv, default python3).
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$repo"
venv="$repo/.venv-bench"
python="${PYTHON:-python3}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/target}"
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1
out="$CARGO_TARGET_DIR/peers"
mkdir -p "$out"

if [ ! -x "$venv/bin/python" ]; then
    echo "==> virtual environment in $venv ($("$python" --version))"
    "$python" -m venv "$venv"
fi
vpy="$venv/bin/python"
export VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH"
echo "==> peers from PyPI"
"$vpy" -m pip install --quiet --upgrade "pip>=23"
"$vpy" -m pip install --quiet "maturin>=1.9.4,<2" "numpy>=2" scipy pytransform3d \
    "pydmps==0.2" "movement-primitives==0.9.1" "mujoco==4.0.0"

echo "==> perimo (pip install --no-build-isolation ., CARGO_TARGET_DIR=$CARGO_TARGET_DIR)"
start=$(date +%s)
"$vpy" -m pip install --quiet --no-build-isolation --force-reinstall --no-deps "$repo"
echo "    built and installed in $(( $(date +%s) - start )) s"

if [ "${PEERS_SKIP_CARGO:-0}" != 1 ]; then
    echo "==> Rust: cargo bench (dmp_step, sim step), load: $(cut -d' ' -f1-3 /proc/loadavg)"
    # The whole output is kept: table.py also reads the single-call medians
    # of the worst-case pass from it.
    cargo bench --bench dmp -- --warm-up-time 1 --measurement-time 3 'dmp_step/6dof' 2>&1 \
        | tee "$out/cargo_dmp.txt" | grep -E '^dmp_step|time:' || true
    cargo bench --bench control -- --warm-up-time 1 --measurement-time 3 'sim step' 2>&1 \
        | tee "$out/cargo_control.txt" | grep -E '^sim step|time:' || true
fi

cd "$repo/benches/peers"
echo "==> DMP peers, load: $(cut -d' ' -f1-3 /proc/loadavg)"
"$vpy" dmp_peers.py "$out/dmp_peers.json"
echo "==> MuJoCo vs perimo World, load: $(cut -d' ' -f1-3 /proc/loadavg)"
"$vpy" mujoco_lwr4.py "$out/mujoco_lwr4.json"
echo
"$vpy" table.py "$out/dmp_peers.json" "$out/mujoco_lwr4.json" "$CARGO_TARGET_DIR/criterion" \
    "$out/cargo_dmp.txt" "$out/cargo_control.txt" | tee "$out/table.md"
