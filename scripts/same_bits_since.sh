#!/usr/bin/env bash
# Builds lithos at an earlier revision beside the working tree and runs every example with
# both builds, comparing all outputs bit for bit (timing keys aside): the guard for
# refactoring and speed work.
#
#   scripts/same_bits_since.sh REV     e.g. scripts/same_bits_since.sh HEAD~3
#
# Needs the shared checks folder beside the checkout (../shared/checks/same_bits.py).
# An example that the older build does not know is reported as missing on one side.
set -euo pipefail
cd "$(dirname "$0")/.."
rev=${1:?give the revision to compare with, e.g. HEAD~1}
check=../shared/checks/same_bits.py
[ -f "$check" ] || { echo "error: $check not found" >&2; exit 2; }
old=$(mktemp -d)
trap 'git worktree remove --force "$old/src" >/dev/null 2>&1 || true; rm -rf "$old"' EXIT
git worktree add --detach "$old/src" "$rev" >/dev/null
(cd "$old/src" && CARGO_TARGET_DIR="$old/target" cargo build --release --quiet)
cargo build --release --quiet
python3 "$check" --run "$old/target/release/lithos" target/release/lithos
