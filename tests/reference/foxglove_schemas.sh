#!/usr/bin/env bash
# The Foxglove well-known JSON Schemas that ballbot logs use, taken from
# Foxglove's published npm package @foxglove/schemas (MIT licence).
#
#   tests/reference/foxglove_schemas.sh           vendor them into crates/ballbot-scenario/schemas/foxglove/
#   tests/reference/foxglove_schemas.sh --check   exit 1 unless the vendored copies equal the published ones
set -euo pipefail
version=2.1.0
names=(FrameTransform SceneUpdate)
root="$(cd "$(dirname "$0")/../.." && pwd)"
dest="$root/crates/ballbot-scenario/schemas/foxglove"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
(cd "$work" && npm pack --silent "@foxglove/schemas@$version" >/dev/null && tar xzf "foxglove-schemas-$version.tgz")
status=0
for name in "${names[@]}"; do
    fresh="$work/$name.json"
    node -e 'const s = require(process.argv[1]); process.stdout.write(JSON.stringify(s[process.argv[2]], null, 2) + "\n");' \
        "$work/package/dist/jsonschema/index.js" "$name" > "$fresh"
    target="$dest/foxglove.$name.json"
    if [ "${1:-}" = "--check" ]; then
        if ! cmp -s "$fresh" "$target"; then
            echo "foxglove schema $name differs from @foxglove/schemas@$version: $target" >&2
            status=1
        fi
    else
        cp "$fresh" "$target"
        echo "wrote $target"
    fi
done
[ "${1:-}" = "--check" ] && [ "$status" = 0 ] && echo "Foxglove schemas match @foxglove/schemas@$version"
exit "$status"
