#!/bin/sh
# The command that plain `mdbook build book` and `mdbook serve book` run for the rlbook
# preprocessor (book.toml's [preprocessor.rlbook]), from the book directory. It runs rlbook in
# the dev profile, the one `cargo test` builds, so a reader who has run the tests compiles
# nothing here; when the binary is not built yet it says what it compiles and how long it took,
# since a first build takes minutes and mdBook prints nothing meanwhile.
set -e
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="${CARGO_TARGET_DIR:-$root/target}/debug/rlbook"
if [ ! -x "$bin" ]; then
    echo "rlbook preprocessor: compiling rlbook (cargo's dev profile) for the book's tags and math;" >&2
    echo "rlbook preprocessor: the first time takes minutes (2 to 3 on 2 idle cores), later builds seconds" >&2
    start=$(date +%s)
    cargo build --manifest-path "$root/Cargo.toml" --bin rlbook >&2
    echo "rlbook preprocessor: compiled in $(( $(date +%s) - start )) s" >&2
fi
exec cargo run --quiet --manifest-path "$root/Cargo.toml" --bin rlbook -- preprocess "$@"
