#!/usr/bin/env bash
# Fetches the MuJoCo shared library and headers that capture-step-sim links against,
# from the official PyPI wheel (mujoco==3.17.0, the version mujoco-rs 7.0.0 binds and
# checks at run time). Idempotent: a second run only checks and exits.
#
# Result (git-ignored by the root .gitignore's `/third_party/mujoco`):
#   third_party/mujoco/lib/libmujoco.so.3.17.0
#   third_party/mujoco/lib/libmujoco.so -> libmujoco.so.3.17.0   (the wheel lacks it)
#   third_party/mujoco/include/mujoco/*.h
#
# Needs python3 with pip (Debian: `apt-get install -y python3-pip`) and network access
# to PyPI. Unpacks with Python's zipfile module, so `unzip` is not needed.
# Prints the directory to put into MUJOCO_DYNAMIC_LINK_DIR (see capture-step-sim/README.md).
set -euo pipefail

MUJOCO_VERSION="3.17.0"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "${here}/.." && pwd)"
dest="${MUJOCO_INSTALL_DIR:-${root}/third_party/mujoco}"
lib="${dest}/lib"
so="libmujoco.so.${MUJOCO_VERSION}"

if [[ -f "${lib}/${so}" && -L "${lib}/libmujoco.so" && -f "${dest}/include/mujoco/mujoco.h" ]]; then
  echo "setup-mujoco: MuJoCo ${MUJOCO_VERSION} already in ${lib}"
  echo "${lib}"
  exit 0
fi

if ! python3 -m pip --version >/dev/null 2>&1; then
  echo "setup-mujoco: python3 with pip is needed (Debian: apt-get install -y python3-pip)" >&2
  exit 1
fi

tmp="$(mktemp -d)"
trap 'rm -rf "${tmp}"' EXIT
echo "setup-mujoco: downloading the mujoco==${MUJOCO_VERSION} wheel from PyPI" >&2
python3 -m pip download --quiet --no-deps --only-binary=:all: --dest "${tmp}" \
  "mujoco==${MUJOCO_VERSION}"
wheel="$(ls "${tmp}"/mujoco-"${MUJOCO_VERSION}"-*.whl 2>/dev/null | head -n 1 || true)"
if [[ -z "${wheel}" ]]; then
  echo "setup-mujoco: pip did not produce a mujoco-${MUJOCO_VERSION} wheel in ${tmp}" >&2
  exit 1
fi

mkdir -p "${lib}" "${dest}/include"
python3 - "${wheel}" "${dest}" "${so}" <<'PY'
import os, shutil, sys, zipfile
wheel, dest, so = sys.argv[1], sys.argv[2], sys.argv[3]
found_so = False
found_header = False
with zipfile.ZipFile(wheel) as z:
    for info in z.infolist():
        name = info.filename
        if name == "mujoco/" + so:
            target = os.path.join(dest, "lib", so)
            found_so = True
        elif name.startswith("mujoco/include/") and not name.endswith("/"):
            target = os.path.join(dest, "include", name[len("mujoco/include/"):])
            found_header = found_header or name.endswith("/mujoco.h")
        else:
            continue
        os.makedirs(os.path.dirname(target), exist_ok=True)
        with z.open(info) as src, open(target + ".part", "wb") as out:
            shutil.copyfileobj(src, out)
        os.replace(target + ".part", target)
if not found_so or not found_header:
    sys.exit("setup-mujoco: the wheel lacks mujoco/%s or mujoco/include/mujoco/mujoco.h" % so)
PY
chmod 0755 "${lib}/${so}"
ln -sfn "${so}" "${lib}/libmujoco.so"
echo "setup-mujoco: MuJoCo ${MUJOCO_VERSION} unpacked into ${dest}" >&2
echo "${lib}"
