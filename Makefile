# The two commands of the README: `make demo` runs a real scenario end to end, `make test` runs
# the whole test suite. Both install what they need first (scripts/setup.sh).
.PHONY: setup demo test verify validate bench fmt python

setup:
	@scripts/setup.sh

demo: setup
	cargo run --release -p granular-cli -- run scenarios/blade_push.toml --out runs/blade_push --force

# The tests: built in the release profile (shared with `make demo`), run by cargo-nextest (test
# binaries side by side, each test in its own process, the slowest first: .config/nextest.toml),
# then the doc examples, then the Python package's tests against its wheel (python/tests). The
# slowest tests are listed in docs/testing.md. LP_NUM_THREADS=0: Mesa's lavapipe (the GPU of CI)
# runs each dispatch on the calling thread instead of handing it to a pool of its own, 20 % faster
# with two test processes on two cores (docs/testing.md); no other device reads it.
test: setup
	LP_NUM_THREADS=0 cargo nextest run --workspace --release --no-fail-fast
	cargo test --workspace --doc --release
	scripts/python-test.sh

# The Python package built and installed into .venv/ (`.venv/bin/python -c "import granular"`).
python: setup
	rm -rf target/wheels
	.venv/bin/maturin build --release --quiet --auditwheel skip -m python/Cargo.toml --out target/wheels
	.venv/bin/pip install --quiet --force-reinstall --no-deps target/wheels/granular-*.whl

# The long verifications, not in CI: the GPU runs every verification case at full size, the
# 1,000- and 10,000-disk CPU/GPU agreement runs, `check` on all 120 thesis cases, and the CLI
# and the wheel built without libhdf5 (the cargo feature hdf5 off: 4 min of type checking).
verify: setup
	LP_NUM_THREADS=0 GRANULAR_VERIFY=full cargo nextest run --workspace --release --no-fail-fast --run-ignored all
	cargo check -p granular-cli -p granular-python --no-default-features

# The thesis's claims beside the stored results (results/: calibration reports, thesis runs) and
# the theories: results/report/report.md and validate.json; the corn lab is run first if it is
# not stored (~7 min on two cores). docs/validation.md.
validate: setup
	cargo run --release -p granular-cli -- validate --out results/report

bench: setup
	cargo run --release -p granular-cli -- bench --preset settle-10k --threads 1 --json
	cargo run --release -p granular-cli -- bench --preset settle-10k --threads 2 --json

fmt:
	cargo fmt --all
