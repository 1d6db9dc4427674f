# Sync (issue 5): poolcap-syncd on the device, `poolcap sync` on the laptop.
#   make bench-sync — a 200 MB session pulled by `poolcap sync` vs plain curl from the same
#                     poolcap-syncd on loopback, same run (9 alternating runs per side, ~30 s);
#                     prints each part alone (network, SHA-256, write, fsync) and curl + fsync for
#                     context; SYNC_BENCH_MB sets the size
# The tests are pytest suites (tests/test_sync_*.py, host/tests/test_sync*.py) and GoogleTests
# (firmware/syncd/tests), run by `make test`.
SYNC_BENCH_MB ?= 200

.PHONY: bench-sync
bench-sync: setup
	@cmake -S firmware -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=$(CMAKE_BUILD_TYPE) >/dev/null
	@cmake --build $(BUILD) --target poolcap-syncd
	@$(PY) firmware/syncd/bench/bench_sync.py $(BUILD) --mb $(SYNC_BENCH_MB)
