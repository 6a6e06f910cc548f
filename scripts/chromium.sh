#!/usr/bin/env bash
# Debian's chromium for tests/test_plots_page.py (playwright drives it through executable_path;
# a browser download is impossible here). Needs root and apt-get; prints the version it finds.
set -euo pipefail
if ! command -v chromium >/dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null \
    || { apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null; }
fi
chromium --version 2>/dev/null | grep -i chromium
