# Quick start: `make render` draws the built-in showcase to showcase.png; `make test` runs the tests;
# `make gallery` re-renders the gallery's pictures (docs/gallery.md, docs/gallery/*.png) whose scenes changed.
# Both first install what is missing (lavapipe, the Vulkan loader, the validation layer, spirv-tools).

CARGO ?= cargo

.PHONY: setup render test bench gallery

setup:
	@bash scripts/setup.sh

# The test profile (dev: opt-level 1, dependencies at 2), not --release: the picture is the same
# bit for bit and lavapipe's drawing dominates its time either way, and `make test` after it then
# builds no dependency twice (one profile for the quick start and the tests).
render: setup
	$(CARGO) run -- render --validate -o showcase.png

# Formatting, lints, then every test (GPU tests run on lavapipe with validation on); every test
# binary runs even after one fails, so a CI log names all the failures at once.
test: setup
	$(CARGO) fmt --check
	$(CARGO) clippy --all-targets -- -D warnings
	$(CARGO) test --no-fail-fast -- --test-threads=2

# The bench keeps the scene it always measured (scenes/simple.toml).
bench: setup
	$(CARGO) run --release -- bench scenes/simple.toml --frames 20

# Every scene in scenes/ at 480x270 into docs/gallery/NAME.png (docs/gallery.md's pictures): the
# gallery suite blesses only the pictures that no longer match their scene, or are missing.
gallery: setup
	$(CARGO) run --release -- check docs/gallery/gallery.toml --bless --report target/gallery-report
