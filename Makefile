# Two commands do all set-up on a fresh Debian machine with a Rust toolchain:
#   make validate   the main job: every system, stage and run; writes reports/
#   make test       the test suite
# Both first install the system packages that are missing (MuJoCo 2.2.2 and libclang for bindgen).

PKGS := libmujoco-dev libclang-dev
# `make test` only: headless Chromium for the screenshot test of reports/index.html and GNU time
# for its browser budget (tests/integration/html.rs).
TEST_PKGS := chromium time
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: deps validate test bench findings

deps:
# A package counts only when installed: `dpkg -s` also succeeds for one removed with its config left.
	@missing=""; for p in $(PKGS); do dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "ok installed" || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
		echo "installing:$$missing"; \
		$(SUDO) apt-get update && $(SUDO) apt-get install -y $$missing; \
	fi

validate: deps
	cargo run --release --bin validate -- all --out reports

# Style first (fmt, clippy: seconds, and they fail fast), then the tests, then the baseline gate on
# the committed baseline (exit 1 on any change of verdict or figure), then the checks that read the
# gate's fresh full-run reports: the browser and size budgets, the declared approximations, and
# docs/FINDINGS.md against this run. Tests and gate share one build (profile `quick`: optimised,
# no fat LTO; the same floating point as release, so the same figures), and the integration tests
# are one binary, so the workspace is compiled once and linked a few times, not a dozen.
# The binary the integration tests were built with: `cargo run` would build it again, since the
# test build's dev-dependencies unify other features into the shared crates.
QUICK_BIN := $(or $(CARGO_TARGET_DIR),target)/quick/validate
test: PKGS += $(TEST_PKGS)
test: deps
	cargo fmt --all --check
	cargo clippy --profile quick --workspace --all-targets -- -D warnings
	cargo test --workspace --profile quick
	$(QUICK_BIN) all --quiet --out target/ci-reports --baseline reports/baseline.json --findings target/ci-findings.md
	XVAL_REPORTS=target/ci-reports XVAL_FINDINGS=target/ci-findings.md cargo test --profile quick --test integration -- --ignored --nocapture full_run

# docs/FINDINGS.md from a full run's summary.json (the test `full_run_findings_doc_is_current`
# checks it against the gate's run in `make test`).
findings: deps
	cargo run --profile quick --bin validate -- all --quiet --out target/findings-reports --findings docs/FINDINGS.md

# Suite time on 1 and 2 jobs against a bare mj_step loop over the same steps; ratios on the last lines.
bench: deps
	cargo bench --bench overhead
