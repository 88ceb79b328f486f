#!/usr/bin/env bash
# The robot-only rarbot-deploy (make robot-build) must link no simulator, GL or Python library:
# it is what runs on a robot's computer. Checks the binary's direct needs (readelf), the whole
# resolved closure (ldd), and that it runs (--help). One exception, said out loud: Debian's
# libopencv_core is built with OpenGL support and itself needs libGLX; GL in the closure is
# accepted only when OpenCV's core is what brings it (an OpenCV built without OpenGL has none).
set -euo pipefail
bin=${1:-build/robot/cpp/apps/rarbot-deploy}
[ -x "$bin" ] || { echo "[robot-only] $bin: not built (make robot-build)"; exit 1; }
needed=$(readelf -d "$bin" | awk '/NEEDED/ {print $5}' | tr -d '[]')
if echo "$needed" | grep -Ei 'mujoco|libGL|libEGL|libOSMesa|libOpenGL|libglfw|libpython'; then
  echo "[robot-only] $bin needs the libraries above directly: the robot-only build must not"
  exit 1
fi
closure=$(ldd "$bin" | awk '/=>/ {print $1 " " $3}')
if echo "$closure" | awk '{print $1}' | grep -Ei 'mujoco|libEGL|libOSMesa|libglfw|libpython'; then
  echo "[robot-only] $bin pulls in the libraries above: the robot-only build must not"
  exit 1
fi
gl_users=""
for lib in $(echo "$closure" | awk '{print $2}'); do
  if readelf -d "$lib" 2>/dev/null | grep NEEDED | grep -Eq 'libGL|libGLX|libOpenGL'; then
    case "$(basename "$lib")" in
      libopencv_core.so*|libGLX.so*|libGL.so*) gl_users="$gl_users $(basename "$lib")" ;;
      *) echo "[robot-only] $lib needs GL: the robot-only build must not pull it in"; exit 1 ;;
    esac
  fi
done
"$bin" --help > /dev/null
echo "[robot-only] $bin: $(echo "$closure" | wc -l) libraries, no MuJoCo, EGL, OSMesa or Python;" \
  "GL only through${gl_users:- nothing}"
