#!/usr/bin/env bash
# Installs every Debian package form2fit needs (idempotent: skips apt when all are present) and
# builds it into build/. Usage: scripts/setup.sh [--no-build] [--with-clang]
# --with-clang adds clang 14 and its sanitizer and libFuzzer runtimes, which scripts/sanitize.sh
# and scripts/fuzz.sh build with. FORM2FIT_WERROR=ON in the environment makes warnings errors
# (CI sets it).
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake pkg-config ccache
  dpkg-dev file            # cpack -G DEB: dpkg-shlibdeps finds the Depends, file finds the ELF files
  libmujoco-dev libqhull-dev  # physics of the simulated cell (its CMake config needs qhull headers)
  libtorch-dev             # the networks (libtorch 1.13, CPU)
  libgloo-dev              # data-parallel training: the Gloo headers libtorch's c10d ProcessGroupGloo includes
  libopenblas0-pthread     # BLAS under libtorch: without it, the reference BLAS (25x slower)
  libopencv-dev            # images, PNG, warps
  libeigen3-dev            # transforms, linear algebra
  libpolyclipping-dev      # polygon offsetting and booleans (Clipper)
  libtinyobjloader-dev     # Wavefront OBJ meshes
  nlohmann-json3-dev       # kit files, metadata
  libcli11-dev             # the command line
  zlib1g-dev               # inflating weight files' records to check their CRCs
  libfmt-dev               # formatting
  libcpp-httplib-dev       # form2fit inspect's local web server
  chromium                 # the inspector's browser tests (driven by playwright-core from npm, below)
  libgtest-dev libgmock-dev libbenchmark-dev
  assimp-testmodels        # third-party OBJ/STL files the kit-maker tests read (not made here)
  python3                  # scripts/paper_tables.sh writes its Markdown tables with it (standard library only)
  python3-dev pybind11-dev # the Python package (python/): the extension form2fit._core
  python3-numpy python3-pytest python3-torch python3-matplotlib  # its arrays, tests, tensors, examples' plots
)

build=1
for arg in "$@"; do
  case "$arg" in
    --no-build) build=0 ;;
    --with-clang) packages+=(clang-14 libclang-rt-14-dev) ;;  # -fsanitize=address,undefined,fuzzer
    *) echo "setup: unknown option '$arg' (known: --no-build, --with-clang)" >&2; exit 2 ;;
  esac
done

sudo_cmd=""
[ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  $sudo_cmd apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# A real depth capture for the Python API's real-camera test: the Middlebury "Aloe" stereo pair and
# its ground-truth disparity, three files out of Debian's opencv-doc (not the whole package).
aloe_dir=build/third_party/middlebury-aloe
if [ ! -f "$aloe_dir/aloeGT.png" ]; then
  echo "setup: extracting Middlebury Aloe from opencv-doc into $aloe_dir"
  tmp=$(mktemp -d)
  (cd "$tmp" && apt-get download -q -o APT::Sandbox::User=root opencv-doc > /dev/null) ||
    { $sudo_cmd apt-get update -q && (cd "$tmp" && apt-get download -q -o APT::Sandbox::User=root opencv-doc > /dev/null); }
  mkdir -p "$aloe_dir"
  data=./usr/share/doc/opencv-doc/examples/data
  dpkg-deb --fsys-tarfile "$tmp"/opencv-doc_*.deb | tar -x -C "$tmp" "$data/aloeL.jpg" "$data/aloeR.jpg" "$data/aloeGT.png"
  cp "$tmp/$data"/aloe{L.jpg,R.jpg,GT.png} "$aloe_dir/"
  rm -rf "$tmp"
fi

# The inspector's browser tests drive Debian's Chromium with playwright-core, pinned in
# src/form2fit/inspect/test/browser/package-lock.json (npm ci: that version exactly; it never
# downloads a browser). Node.js 20 or newer: the machine's, else Debian's nodejs and npm.
if ! command -v npm > /dev/null; then
  echo "setup: installing nodejs npm"
  $sudo_cmd apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -q --no-install-recommends nodejs npm
fi
browser_dir=src/form2fit/inspect/test/browser
if ! cmp -s "$browser_dir/package-lock.json" "$browser_dir/node_modules/.form2fit-lock.json" 2> /dev/null; then
  echo "setup: npm ci in $browser_dir (playwright-core for the browser tests)"
  (cd "$browser_dir" && npm ci --no-audit --no-fund --loglevel=error > /dev/null) ||
    { echo "setup: npm ci failed in $browser_dir (it needs the npm registry)"; exit 1; }
  cp "$browser_dir/package-lock.json" "$browser_dir/node_modules/.form2fit-lock.json"
fi

[ "$build" = 1 ] || exit 0
echo "setup: building into build/ (log: build.log)"
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFORM2FIT_WERROR="${FORM2FIT_WERROR:-OFF}" > build.log 2>&1 || { tail -30 build.log; exit 1; }
cmake --build build -j"$(nproc)" >> build.log 2>&1 || { grep -E 'error' -A3 build.log | head -40; exit 1; }
echo "setup: done, the tool is build/form2fit"
