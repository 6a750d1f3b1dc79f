#!/bin/sh
# Issue 18's rule: no function in core/, planners/ or bench/ is longer than MAX lines (tests
# aside). Measured as universal-ctags sees functions: from the line of the definition to the line
# of its closing brace. Usage: function_length_test.sh SOURCE_DIR [MAX]
# Skips, with the project's marker, only where ctags (Debian's universal-ctags) is not installed.
set -eu
src=$1
max=${2:-120}
ctags=$(command -v ctags || true)
if [ -z "$ctags" ] || ! "$ctags" --version 2>/dev/null | grep -q "Universal Ctags"; then
  echo "skipped by the test: universal-ctags (Debian package universal-ctags) not installed"
  exit 0
fi
cd "$src"
tags=$("$ctags" -R --languages=C++ --kinds-C++=f --fields=+ne --exclude=node_modules -x \
  --_xformat='%{line}	%{end}	%{input}	%{name}' core planners bench)
count=$(printf '%s\n' "$tags" | grep -c . || true)
if [ "$count" -lt 100 ]; then
  echo "ctags found only $count functions in core, planners and bench of $src: the measurement is broken"
  exit 1
fi
long=$(printf '%s\n' "$tags" | awk -F'\t' -v max="$max" \
  '$2 != "" { n = $2 - $1 + 1; if (n > max) printf "%s:%s %s is %d lines (limit %d)\n", $3, $1, $4, n, max }')
if [ -n "$long" ]; then
  echo "functions over $max lines; split them into named steps:"
  printf '%s\n' "$long"
  exit 1
fi
echo "$count functions in core, planners and bench, none over $max lines"
