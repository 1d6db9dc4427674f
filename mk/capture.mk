# Segmentation pipeline (firmware/lib/segment): issue 3.
#   make bench-capture — CPU per frame of scaled decode + background model + clean-up + encoding
#                        at 1280x720 120 fps (MOG2 and CNT) and 1920x1080 60 fps, paced for
#                        BENCH_SECONDS (default 60), against the scaled-decode floor (paced at the
#                        camera's rate like ours; back to back as floor_ratio_hot) and a naive
#                        OpenCV pipeline in the same run. "Ours" is poolcapd's CPU minus the replay
#                        device's pacing thread (the camera stand-in, printed as camera_standin_ms;
#                        firmware/lib/segment/bench/README.md says why). Last line:
#                        capture: fps_in=… fps_out=… dropped=… cpu_ms_per_frame=… floor_ratio=… floor_ratio_hot=… naive_ratio=… camera_standin_ms=…
#   make segeval SCENE=path/stem — precision/recall/F of every model on a poolcap synth scene
.PHONY: bench-capture segeval
bench-capture: build
	@POOLCAP_BUILD=$(BUILD) $(PY) firmware/lib/segment/bench/bench_capture.py

segeval: build
	@test -n "$(SCENE)" || { echo "make segeval SCENE=OUT (from poolcap synth -o OUT)"; exit 2; }
	$(BUILD)/tools/segeval/poolcap-segeval $(SCENE).v4l2rec --truth $(SCENE).truth.npz
