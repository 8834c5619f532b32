#!/usr/bin/env bash
# Installs what specula needs on Debian/Ubuntu: the lavapipe Vulkan driver, the Vulkan loader,
# the Khronos validation layer and spirv-tools. Quietly does nothing when all are present.
set -euo pipefail
need=()
have() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
for p in mesa-vulkan-drivers libvulkan1 vulkan-validationlayers spirv-tools; do
  have "$p" || need+=("$p")
done
[ ${#need[@]} -eq 0 ] && exit 0
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
echo "setup: installing ${need[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
