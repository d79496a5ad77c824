# Two entry points for a fresh clone: `make report` (the main job) and `make test` (every check).
# Both create a virtual environment in .venv with pinned versions (constraints.txt) and build
# the Rust extension into it.
VENV ?= .venv
PY := $(VENV)/bin/python
export VIRTUAL_ENV := $(abspath $(VENV))

.PHONY: report demo test setup rust-checks python-checks bench

$(VENV)/.deps: constraints.txt pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q -c constraints.txt maturin numpy scipy casadi matplotlib pytest clarabel ruff shapely pymap3d minsnap-trajectories hypothesis pymavlink rosbags mavsdk rotorpy dask distributed pyarrow
	touch $@

setup: $(VENV)/.deps
	$(VENV)/bin/maturin develop --release --quiet

report: setup
	$(VENV)/bin/tofly report --out out/report

demo: setup
	$(VENV)/bin/tofly demo --out out

rust-checks: $(VENV)/.deps
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	cargo test -p tofly-core
	RUSTDOCFLAGS="-D warnings" cargo doc -p tofly-core --no-deps --quiet

python-checks: setup
	$(VENV)/bin/ruff check python tests benches examples
	$(PY) -m pytest -q

test: rust-checks python-checks

# The Rust benchmarks (docs/benchmarks.md): the two-point solve's latency and throughput, and the
# waypoint optimiser on the pmm tracks, cold and warm.
bench:
	cargo bench -p tofly-core --bench steer -- zzz
	cargo bench -p tofly-core --bench waypoints
