# Quick start: `make render` draws the built-in showcase to showcase.png; `make test` runs the tests.
# Both first install what is missing (lavapipe, the Vulkan loader, the validation layer, spirv-tools).

CARGO ?= cargo

.PHONY: setup render test bench

setup:
	@bash scripts/setup.sh

render: setup
	$(CARGO) run --release -- render --validate -o showcase.png
	@echo "wrote showcase.png"

# Formatting, lints, then every test (GPU tests run on lavapipe with validation on).
test: setup
	$(CARGO) fmt --check
	$(CARGO) clippy --all-targets -- -D warnings
	$(CARGO) test -- --test-threads=2

bench: setup
	$(CARGO) run --release -- bench --frames 20
