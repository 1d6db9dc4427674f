# arm64 (Raspberry Pi 4/5, Debian 12 / Raspberry Pi OS bookworm) cross build and unit tests under
# qemu-user: firmware/cross/README.md. Not part of `make test` (about 6 minutes on 2 cores from a
# clean build, 2 when only the tests run again).
.PHONY: check-arm64 setup-arm64 check-arm64-parity
setup-arm64:
	@scripts/arm64-setup.sh

check-arm64:
	@scripts/arm64-check.sh

# the segmenter's scores and masks on one synthetic scene, amd64 against arm64 (after check-arm64)
check-arm64-parity: build
	@scripts/arm64-parity.sh
