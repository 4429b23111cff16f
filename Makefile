# Two commands do all set-up on a fresh Debian machine with a Rust toolchain:
#   make validate   the main job: every system, stage and run; writes reports/
#   make test       the test suite
# Both first install the system packages that are missing (MuJoCo 2.2.2 and libclang for bindgen).

PKGS := libmujoco-dev libclang-dev
# `make test` only: headless Chromium for the screenshot test of reports/index.html and GNU time
# for its browser budget (tests/html.rs).
TEST_PKGS := chromium time
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: deps validate test bench

deps:
# A package counts only when installed: `dpkg -s` also succeeds for one removed with its config left.
	@missing=""; for p in $(PKGS); do dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "ok installed" || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
		echo "installing:$$missing"; \
		$(SUDO) apt-get update && $(SUDO) apt-get install -y $$missing; \
	fi

validate: deps
	cargo run --release --bin validate -- all --out reports

# The tests, then the baseline gate on the committed baseline (exit 1 on any change of verdict or
# figure), then the browser and size budgets on the gate's full-run reports.
test: PKGS += $(TEST_PKGS)
test: deps
	cargo test --workspace
	cargo run --release --bin validate -- all --quiet --out target/ci-reports --baseline reports/baseline.json
	XVAL_REPORTS=target/ci-reports cargo test --test html -- --ignored --nocapture a_full_runs_pages_open_within_the_browser_budget

# Suite time on 1 and 2 jobs against a bare mj_step loop over the same steps; ratios on the last lines.
bench: deps
	cargo bench --bench overhead
