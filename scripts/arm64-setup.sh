#!/usr/bin/env bash
# Set-up for `make check-arm64` (firmware/cross/README.md): the Debian cross toolchain and
# qemu-user on this machine, and an arm64 sysroot with the device libraries in a cache directory
# under the arm64 build dir. Idempotent: a second run checks and returns quickly; it downloads only
# when something is missing or firmware/cross/sysroot-packages.txt changed.
#
#   scripts/arm64-setup.sh            # sysroot in build-arm64/sysroot
#   ARM64_DIR=DIR scripts/arm64-setup.sh
#   ARM64_MIRROR="URI SUITE [URI SUITE ...]" scripts/arm64-setup.sh   # other mirror(s)
#
# Nothing here touches the amd64 packages the normal build uses: the arm64 libraries are unpacked
# into the sysroot, never installed into this machine's dpkg database (see the README for why).
set -euo pipefail
cd "$(dirname "$0")/.."

ARM64_DIR=${ARM64_DIR:-build-arm64}
SYSROOT="$ARM64_DIR/sysroot"
LIST=firmware/cross/sysroot-packages.txt
SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo

# 1. Tools on this machine (amd64): cross compiler, user-mode emulator, sysroot builder (gpg: it
#    checks the archive signatures).
host_pkgs="g++-aarch64-linux-gnu qemu-user-static mmdebstrap gpg"
missing=""
for p in $host_pkgs; do
  [ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)" = "install ok installed" ] || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "arm64-setup: installing Debian packages:$missing"
  $SUDO apt-get update -qq
  # Simulate first: this must only add packages, never remove one the normal build uses.
  if DEBIAN_FRONTEND=noninteractive apt-get -s install --no-install-recommends $missing | grep -q '^Remv '; then
    echo "arm64-setup: installing$missing would remove packages; refusing (run apt-get -s install$missing to see which)" >&2
    exit 1
  fi
  DEBIAN_FRONTEND=noninteractive nice -n 19 $SUDO apt-get install -y -qq --no-install-recommends $missing
fi

# 2. The arm64 sysroot: the listed packages and their dependencies, unpacked (not configured:
#    a sysroot only needs the files; no arm64 maintainer script ever runs on this machine).
pkgs=$(grep -v '^\s*#' "$LIST" | grep -v '^\s*$' | sort -u | tr '\n' ',' | sed 's/,$//')
codename=$(. /etc/os-release && echo "$VERSION_CODENAME")
# The mirrors this machine's apt already uses for this release (main, updates, security), so the
# sysroot holds the same point release as the host and as a Pi on Raspberry Pi OS of that release.
if [ -z "${ARM64_MIRROR:-}" ]; then
  ARM64_MIRROR=$(apt-get indextargets --format '$(SITE) $(RELEASE)' 'Identifier: Packages' 'Component: main' |
                 awk -v c="$codename" '$2 == c || index($2, c "-") == 1' | sort -u | tr '\n' ' ')
fi
[ -n "${ARM64_MIRROR// /}" ] || { echo "arm64-setup: no apt source for $codename found; set ARM64_MIRROR='URI SUITE ...'" >&2; exit 1; }
# layout= names the post-processing below: a change to it rebuilds existing sysroots.
want="layout=2 codename=$codename packages=$pkgs mirror=$ARM64_MIRROR"
stamp="$SYSROOT/.poolcap-sysroot"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  exit 0
fi

echo "arm64-setup: building the arm64 sysroot in $SYSROOT ($(echo "$pkgs" | tr ',' ' ' | wc -w) packages and their dependencies)"
mkdir -p "$ARM64_DIR"
tmp="$SYSROOT.partial"
rm -rf "$tmp"
sources=()
set -- $ARM64_MIRROR
while [ $# -ge 2 ]; do sources+=("deb [arch=arm64] $1 $2 main"); shift 2; done
# --skip=cleanup/apt/cache keeps the .deb files for the alternatives step below; removed after it.
nice -n 19 mmdebstrap --quiet --variant=extract --architectures=arm64 --include="$pkgs" \
  --skip=cleanup/apt/cache --aptopt='Acquire::Retries "3"' "$codename" "$tmp" "${sources[@]}"

# Absolute symbolic links (e.g. lib*.so -> /lib/aarch64-linux-gnu/lib*.so.N) would point into this
# machine's own root when the linker or qemu follows them: make them relative to the sysroot.
root=$(cd "$tmp" && pwd)
find "$root" -type l -lname '/*' -print0 |
  while IFS= read -r -d '' link; do
    target=$(readlink "$link")
    ln -sfn "$(realpath -ms --relative-to="$(dirname "$link")" "$root$target")" "$link"
  done

# Some libraries reach their users only through Debian's alternatives, which the packages'
# maintainer scripts set up (OpenCV's core needs libblas.so.3 and liblapack.so.3 that way). Do what
# those `update-alternatives --install LINK NAME PATH PRIORITY` calls would: for each link, the
# installed choice of highest priority.
for deb in "$root"/var/cache/apt/archives/*.deb; do
  dpkg-deb --ctrl-tarfile "$deb" | tar -xOf - --wildcards './postinst' 2>/dev/null || true
done | sed -e ':a' -e '/\\$/N; s/\\\n//; ta' |
  awk '{gsub(/"/, "")} $1 == "update-alternatives" && $2 == "--install" && NF >= 6 {print $6, $3, $5}' |
  sort -k1,1nr | awk '{print $2, $3}' |
  while read -r link path; do
    if [ -e "$root$path" ] && [ ! -e "$root$link" ]; then
      ln -sfn "$(realpath -ms --relative-to="$(dirname "$root$link")" "$root$path")" "$root$link"
    fi
  done
rm -f "$root"/var/cache/apt/archives/*.deb

# qemu -L looks up every absolute path in the sysroot first: its own /dev (device nodes made by
# mmdebstrap: a /dev/ptmx there has no devpts beside it, so opening it fails with ENODEV), /proc,
# /sys, /run and /tmp would shadow the live ones. A sysroot needs none of them.
rm -rf "$root"/dev "$root"/proc "$root"/sys "$root"/run "$root"/tmp "$root"/var/tmp

echo "$want" > "$tmp/.poolcap-sysroot"
rm -rf "$SYSROOT"
mv "$tmp" "$SYSROOT"
echo "arm64-setup: sysroot ready ($(du -sh "$SYSROOT" | cut -f1))"
