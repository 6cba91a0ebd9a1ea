# flexcrank: the two commands a fresh machine needs are `make reproduce` and `make test`.
CARGO ?= cargo
BIN := target/release/flexcrank
RESULTS ?= results

.PHONY: all build test reproduce bench bench-ci golden fmt clippy clean

all: build

build:
	$(CARGO) build --release --locked

## make test: formatting, lints and rustdoc (warnings are errors), every test (release profile), snapshots checked,
## then the Python package's tests (make test-python). rustdoc runs in the release profile
## so that it reuses the dependencies clippy has checked; the core crate is compiled once
## for the tests, the CLI and the Python extension (hack/Cargo.toml says how).
test:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --release --locked --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --release --no-deps --lib --locked
	INSTA_UPDATE=no $(CARGO) test --release --locked
	$(MAKE) test-python

## make test-python: the Python package in its own virtual environment under
## target/py-venv: numpy, scipy, pytest, pandas and matplotlib (the last two for the
## plotting example examples/python/compare_plot.py, which the tests run) and the package
## (`pip install .`, maturin), then pytest python/tests (which also runs the release CLI,
## built first, for the bit checks).
PY_VENV := target/py-venv
PYTHON ?= python3
.PHONY: test-python py-venv bench-python
py-venv:
	test -x $(PY_VENV)/bin/python || $(PYTHON) -m venv $(PY_VENV)
	$(PY_VENV)/bin/python -m pip install --quiet numpy scipy pytest pandas matplotlib
	$(PY_VENV)/bin/python -m pip install --quiet .

test-python: build py-venv
	cd python/tests && ../../$(PY_VENV)/bin/python -m pytest -q

## make bench-python (not part of make test): what the Python layer costs over the Rust
## core, and SciPy's DOP853 on the same model (benches/python/overhead.py). The issue's
## figure, flexcrank.responses of 1,000 designs against the same work from Rust (the
## criterion bench benches/responses.rs, built here and run by the script in rounds
## alternating with the Python calls), prints both medians and their ratio; the other
## Rust figures come from examples/response.rs (built here). README's Python section has
## the figures.
bench-python: build py-venv
	$(CARGO) build --release --locked --example response --example residuals
	$(CARGO) bench --locked --bench responses --no-run
	$(PY_VENV)/bin/python benches/python/overhead.py

## make reproduce: the main job. Builds in release mode, then regenerates every result under $(RESULTS)/.
reproduce: build
	mkdir -p $(RESULTS)/rigs
	$(BIN) simulate experiments/rigs/simeon.toml --out $(RESULTS)/rigs/simeon.csv
	$(BIN) simulate experiments/rigs/paper-rig.toml --out $(RESULTS)/rigs/paper-rig.csv
	$(BIN) reproduce --studies experiments/studies --out-dir $(RESULTS)

## make bench: criterion benchmarks (wall clock).
bench:
	$(CARGO) bench --locked

## make bench-ci: a short criterion smoke run.
bench-ci:
	$(CARGO) bench --locked --bench integrator --bench ga -- --warm-up-time 0.5 --measurement-time 1 --sample-size 10

## make bench-gate: instruction counts (gungraun, callgrind) against golden/perf/instructions.toml;
## fails when a kernel needs > 2 % more instructions. Needs valgrind and gungraun-runner
## (scripts/perf/ci.sh installs them; CI runs that).
.PHONY: bench-gate bench-baseline
bench-gate:
	scripts/perf/gate.sh

## make bench-baseline: re-mint golden/perf/instructions.toml after an intended change (review the diff).
bench-baseline:
	scripts/perf/gate.sh --mint

## make golden: re-bless insta snapshots under golden/ after reviewing the diff.
golden:
	INSTA_UPDATE=always $(CARGO) test --release --locked

fmt:
	$(CARGO) fmt --all

clean:
	$(CARGO) clean
	rm -rf $(RESULTS)
