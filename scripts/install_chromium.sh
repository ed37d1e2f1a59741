#!/bin/sh
# Install headless Chromium for tests/test_browser.py (Debian/Ubuntu, as root).
# Prints the path of the browser on success; exits non-zero if it cannot install.
set -eu
for name in chromium chromium-browser google-chrome google-chrome-stable; do
    if command -v "$name" >/dev/null 2>&1; then
        command -v "$name"
        exit 0
    fi
done
if [ "$(id -u)" -ne 0 ]; then
    echo "install_chromium.sh: needs root for apt-get (run: sudo $0)" >&2
    exit 1
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "install_chromium.sh: no apt-get on this system" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq >&2
# Debian ships "chromium"; Ubuntu's "chromium-browser" is a snap wrapper.
apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >&2 \
    || apt-get install -y -qq --no-install-recommends chromium-browser >&2
for name in chromium chromium-browser; do
    if command -v "$name" >/dev/null 2>&1; then
        command -v "$name"
        exit 0
    fi
done
echo "install_chromium.sh: chromium was installed but is not on PATH" >&2
exit 1
