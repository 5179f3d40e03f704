#!/usr/bin/env bash
# Install what the Foxglove check needs (scripts/foxglove_check.sh), cached and idempotent
# like scripts/setup.sh:
#   - Debian's chromium (apt-get, as root), for a real browser without a display;
#   - into .foxglove/ at the repository root, with npm: the Foxglove Studio web app
#     @foxglove/studio-base 1.48.0 (MPL-2.0; its assets/ are the prebuilt app), React 17
#     (react and react-dom 17.0.2, whose UMD builds the app expects as globals) and
#     puppeteer-core (no browser download: PUPPETEER_SKIP_DOWNLOAD=1).
# When .foxglove/ already holds these versions (a hash stamp of this script), it does
# nothing and returns within a second.
#
# Environment:
#   CHROMIUM=/path/to/chromium   use this browser instead of Debian's (no apt-get).
#   HERALD_SETUP_FORCE=1         reinstall even when the stamp matches.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
TOOLS="$ROOT/.foxglove"
STAMP="$TOOLS/.herald_foxglove_stamp"
PACKAGES=(@foxglove/studio-base@1.48.0 react@17.0.2 react-dom@17.0.2 puppeteer-core@24.43.1)

log() { printf 'foxglove_setup.sh: %s\n' "$*" >&2; }
die() { printf 'foxglove_setup.sh: error: %s\n' "$*" >&2; exit 1; }

want="$(sha256sum < "$ROOT/scripts/foxglove_setup.sh" | cut -d' ' -f1)"
browser="${CHROMIUM:-/usr/bin/chromium}"
if [ -z "${HERALD_SETUP_FORCE:-}" ] && [ -x "$browser" ] && [ -f "$STAMP" ] \
        && [ "$(cat "$STAMP")" = "$want" ] \
        && [ -f "$TOOLS/node_modules/@foxglove/studio-base/assets/index.js" ]; then
    log ".foxglove is up to date ($TOOLS)"
    exit 0
fi

# --- a browser ---------------------------------------------------------------
if [ ! -x "$browser" ]; then
    [ -z "${CHROMIUM:-}" ] || die "CHROMIUM=$CHROMIUM is not an executable."
    command -v apt-get >/dev/null 2>&1 || die "no $browser and no apt-get: install \
Chromium and set CHROMIUM=/path/to/chromium."
    [ "$(id -u)" = "0" ] || die "no $browser: run as root, or \
'sudo apt-get install -y chromium' (Debian), or set CHROMIUM=/path/to/chromium."
    log "installing Debian's chromium (apt-get)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
    [ -x "$browser" ] || die "apt-get installed chromium, but $browser is missing."
fi

# --- the app and the driver --------------------------------------------------
command -v npm >/dev/null 2>&1 || die "npm not found: install Node.js 18 or later \
(Debian: apt-get install nodejs npm)."
mkdir -p "$TOOLS"
rm -f "$STAMP"
cat > "$TOOLS/package.json" <<'EOF'
{"name": "herald-sim-foxglove-check", "private": true,
 "description": "The Foxglove app and browser driver of scripts/foxglove_check.sh"}
EOF
log "installing ${PACKAGES[*]} into $TOOLS (npm)"
(cd "$TOOLS" && PUPPETEER_SKIP_DOWNLOAD=1 npm install --no-audit --no-fund \
    --loglevel=error --save-exact "${PACKAGES[@]}" >/dev/null)
[ -f "$TOOLS/node_modules/@foxglove/studio-base/assets/index.js" ] \
    || die "npm did not install the app's assets (node_modules/@foxglove/studio-base/assets)."
echo "$want" > "$STAMP"
log "done: $TOOLS, browser $browser"
