# registration room: body model, registration (default tracker + thesis-faithful PSO), sides, fill
.PHONY: bench-register
bench-register: setup
	$(PY) -m poolcap.register.bench
# the whole chain (camera, poolcapd, sync, every stage) on device recordings of several scenes,
# against their truth: scripts/bench_recordings.py (SEEDS, default 1-5, a minute each; ARGS="--again
# PARAMS.toml" re-analyses the same recordings with other parameters)
.PHONY: bench-recordings
bench-recordings: build
	cd scripts && ../$(PY) bench_recordings.py $(ARGS) $(SEEDS)
