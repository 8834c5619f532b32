#!/usr/bin/env bash
# Installs what specula needs on Debian/Ubuntu: the lavapipe Vulkan driver, the Vulkan loader,
# the Khronos validation layer and spirv-tools; and Debian's chromium, for the test that opens
# `specula check`'s HTML report in a browser (optional: that test is skipped without it); and
# xvfb, the virtual X server the `specula view` tests open their window on, and xdotool, which
# resizes, drags and types into that window (those tests are skipped without them).
# Quietly does nothing when all are present.
set -euo pipefail
need=()
have() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
# The window (winit on X11) loads libX11, libxkbcommon-x11, libXcursor, libXi and libXrandr at run time.
for p in mesa-vulkan-drivers libvulkan1 vulkan-validationlayers spirv-tools xvfb xdotool \
  libx11-xcb1 libxkbcommon-x11-0 libxcursor1 libxi6 libxrandr2; do
  have "$p" || need+=("$p")
done
browser=()
have chromium || [ -x /usr/bin/chromium ] || browser=(chromium)
[ ${#need[@]} -eq 0 ] && [ ${#browser[@]} -eq 0 ] && exit 0
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
echo "setup: installing ${need[*]} ${browser[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
if [ ${#need[@]} -gt 0 ]; then
  $sudo apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
# Not every distribution has a `chromium` package (Ubuntu ships a snap): go on without it.
if [ ${#browser[@]} -gt 0 ]; then
  $sudo apt-get install -y -qq --no-install-recommends chromium >/dev/null 2>&1 ||
    echo "setup: chromium not installed; the HTML report's browser test will be skipped" >&2
fi
