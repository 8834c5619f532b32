#!/bin/sh
# Lookup error against map resolution: WavyLinesCube.exr converted (on the GPU, `specula envmap`)
# to each layout at several sizes, a mirror sphere rendered through each, compared with the same
# sphere read from the original 256-pixel cube. Usage: scripts/envmap-error.sh [SPECULA_BINARY]
set -eu
BIN=${1:-target/release/specula}
DATA=${SPECULA_DATA:-../shared/data}
SRC=$(realpath "$DATA/openexr-images/WavyLinesCube.exr")
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
scene() { # $1 environment line
cat <<EOS
[output]
width = 192
height = 192
color = "rgba32f"
[camera]
position = [0.0, 0.0, 3.2]
look_at = [0.0, 0.0, 0.0]
fov_y = 40.0
[environment]
$1
show = false
[[materials]]
name = "mirror"
shading = "unlit"
color = [0.0, 0.0, 0.0]
reflect = "environment"
reflectivity = 1.0
[[objects]]
mesh = "sphere"
material = "mirror"
EOS
}
scene "cube = \"$SRC\"" > "$T/ref.toml"
"$BIN" render "$T/ref.toml" -o "$T/ref.exr" >/dev/null
printf '%-8s %6s %12s %10s %10s\n' layout size map_texels rmse flip
for to in cube latlong sphere; do
  for n in 16 32 64 128 256 512; do
    "$BIN" envmap "$SRC" "$T/m.exr" --to $to --size $n >/dev/null
    case $to in
      cube) env="cube = \"$T/m.exr\""; texels=$((6 * n * n)) ;;
      latlong) env="equirect = \"$T/m.exr\""; texels=$((2 * n * n)) ;;
      sphere) env="sphere = \"$T/m.exr\""; texels=$((n * n)) ;;
    esac
    scene "$env" > "$T/s.toml"
    "$BIN" render "$T/s.toml" -o "$T/s.exr" >/dev/null
    line=$("$BIN" diff "$T/ref.exr" "$T/s.exr")
    rmse=$(echo "$line" | awk '{print $2}')
    flip=$(echo "$line" | awk '{print $7}')
    printf '%-8s %6s %12s %10s %10s\n' $to $n $texels $rmse $flip
  done
done
