# The two commands of the README: `make demo` runs a real scenario end to end, `make test` runs
# the whole test suite. Both install what they need first (scripts/setup.sh).
.PHONY: setup demo test bench fmt

setup:
	@scripts/setup.sh

demo: setup
	cargo run --release -p granular-cli -- run scenarios/blade_push.toml --out runs/blade_push --force

test: setup
	cargo test --workspace --release

bench: setup
	cargo run --release -p granular-cli -- bench --preset settle-10k --threads 1 --json
	cargo run --release -p granular-cli -- bench --preset settle-10k --threads 2 --json

fmt:
	cargo fmt --all
