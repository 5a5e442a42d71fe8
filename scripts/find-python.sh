#!/usr/bin/env bash
# Prints a working interpreter for the wanted minor version (default 3.12, the Lambda runtime).
# A pyenv shim can exist without being active, so each candidate is actually run.
set -u
want="${1:-3.12}"
for cand in "python$want" /root/.pyenv/versions/"$want".*/bin/python"$want" \
            "$HOME"/.pyenv/versions/"$want".*/bin/python"$want" /usr/bin/python"$want" \
            /usr/local/bin/python"$want"; do
  if out=$("$cand" -c 'import sys; print(sys.executable)' 2>/dev/null); then
    echo "$out"; exit 0
  fi
done
exit 1
