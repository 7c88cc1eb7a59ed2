# shellcheck shell=bash disable=SC2034  # fail is the sourcing script's
# Shared by the CLI fault scripts (sourced; they set J, the jamfam binary, and fail=0).
# expect_out CODE PATTERN ARGS...: run jamfam ARGS; the exit code must be CODE and PATTERN
# (grep, case-insensitive) must occur in its standard output or error; else a FAIL line, fail=1.
expect_out() {
  local want="$1" pat="$2"; shift 2
  local out rc
  out=$("$J" "$@" 2>&1); rc=$?
  if [ $rc -ne "$want" ] || ! grep -qi -- "$pat" <<<"$out"; then
    echo "FAIL: jamfam $* -> rc=$rc, output: $(head -c 600 <<<"$out") (wanted exit $want and /$pat/)"; fail=1
  fi
}
# same_bytes LABEL FILE COPY: FILE must still equal COPY (what a refused command must not touch).
same_bytes() {
  cmp -s "$2" "$3" || { echo "FAIL: $1 modified $2"; fail=1; }
}
