#!/usr/bin/env bash
# Build the documentation site into docs/_build/html (see docs/README.md).
#
#   bash docs/build.sh          # from the repository root, in the Python environment to use
#
# Installs gaitopt with its docs extra into the current Python (use a virtual environment on
# a system Python that is "externally managed"), installs Debian's chromium for the browser
# check (tests/test_docs_site.py) when it is missing and this is a root shell on Debian, then
# runs Sphinx with warnings as errors. The notebooks are executed, the CLI reference, the API
# pages and the paper's figures are generated: everything under docs/_build, docs/_generated,
# docs/notebooks and docs/api/generated is made here and not kept in git.
set -euo pipefail
cd "$(dirname "$0")/.."

python3 -m pip install --quiet ".[docs]"

if ! command -v chromium >/dev/null 2>&1; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        echo "docs/build.sh: installing Debian's chromium for the browser check"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
    else
        echo "docs/build.sh: chromium is missing (the browser check needs it:" \
             "apt-get install chromium as root)" >&2
    fi
fi

rm -rf docs/_build docs/_generated docs/notebooks docs/api/generated
export MPLBACKEND=Agg PYDEVD_DISABLE_FILE_VALIDATION=1
start=$(date +%s)
python3 -m sphinx -W --keep-going -b html docs docs/_build/html
echo "docs/build.sh: built docs/_build/html/index.html in $(( $(date +%s) - start )) s"
