# Helpers of the study scripts, which source this file; it runs nothing itself.

# summary FILE KEY[.KEY...] [FORMAT]: one value of the JSON summary that `evowalk run
# --summary-json FILE` wrote, as Python's format() writes it with FORMAT (".3f", say), or as it
# is; true and false in lower case.
summary() {
  python3 -c 'import json, sys
value = json.load(open(sys.argv[1]))
for key in sys.argv[2].split("."):
    value = value[key]
if isinstance(value, bool):
    print(str(value).lower())
else:
    print(format(value, sys.argv[3] if len(sys.argv) > 3 else ""))' "$@"
}

# median NUMBER...: the median of the numbers.
median() {
  printf '%s\n' "$@" | sort -g |
    awk '{v[NR] = $1} END {print (NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2)}'
}

# calc EXPRESSION [NAME=VALUE...]: the value of an awk expression of the named numbers, with
# three decimals: calc 'b / (2 * a)' a=1 b=3.
calc() {
  local expression=$1
  shift
  local assignments=()
  for pair in "$@"; do assignments+=(-v "$pair"); done
  awk "${assignments[@]}" "BEGIN {printf \"%.3f\", $expression}"
}
