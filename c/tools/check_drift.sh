#!/bin/sh
# The float32 sources are the float64 ones with types and literals changed. Normalize each
# *_f32.c to float64 (float -> double, _f32 -> _f64, FLT_ -> DBL_, 1.0f -> 1.0) and diff it with
# its *_f64.c, both without their first line (the comment naming the precision): any other
# difference is drift between the copies and fails.
set -eu
src="$(dirname "$0")/../src"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
status=0
for f32 in "$src"/*_f32.c; do
    f64="${f32%_f32.c}_f64.c"
    sed -E -e '1d' -e '/^#include/!s/\bfloat\b/double/g' -e 's/_f32\b/_f64/g; s/\bFLT_/DBL_/g' \
        -e 's/\b([0-9]+\.[0-9]+)f\b/\1/g' "$f32" >"$tmp/a"
    sed -e '1d' "$f64" >"$tmp/b"
    if diff -u --label "$(basename "$f32") as float64" --label "$(basename "$f64")" \
            "$tmp/a" "$tmp/b"; then
        echo "no drift: $(basename "$f32") = $(basename "$f64") up to types and literals"
    else
        status=1
    fi
done
exit $status
