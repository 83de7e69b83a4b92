#!/usr/bin/env bash
# Builds the seed corpora of the fuzz targets from the shipped files, and libFuzzer dictionaries
# of their keywords, under fuzz/corpus/ (generated: not committed, see .gitignore):
#   corpus/model/  models/*.ron, models/examples/*.ron
#   corpus/study/  models/studies/*.ron
#   corpus/expr/   every quoted expression of those files, and a few grammar corner cases
#   corpus/{ron,expr}.dict
# Usage: fuzz/seed.sh   then e.g.
#   cd fuzz && cargo +nightly fuzz run model corpus/model -- -dict=corpus/ron.dict -max_total_time=180
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
models="$here/../models"
out="$here/corpus"
rm -rf "$out/expr" "$out/model" "$out/study"
mkdir -p "$out/expr" "$out/model" "$out/study"

cp "$models"/*.ron "$out/model/"
for f in "$models"/examples/*.ron; do cp "$f" "$out/model/examples-$(basename "$f")"; done
cp "$models"/studies/*.ron "$out/study/"

# Expressions: the quoted values of numeric fields (value, x, radius, …) in every shipped file;
# a file per distinct text, named by its hash so that reruns give the same corpus.
n=0
while IFS= read -r e; do
    printf '%s' "$e" > "$out/expr/$(printf '%s' "$e" | sha1sum | cut -c1-16)"
    n=$((n + 1))
done < <(cat "$models"/*.ron "$models"/*/*.ron \
    | grep -oE '\b(value|x|radius|radius_from|radius_to|youngs_modulus|stiffness|k|c|e|m|j|amplitude|penalty|rs|at|factor|density|second_moment_of_area|area): *"[^"]*"' \
    | sed -E 's/^[a-z_]+: *"(.*)"$/\1/' | sort -u)
for e in '-2^2' '2^3^2' '2^-3^2' '--x' '-(-(x))' 'sqrt(abs(-x)) * pi / 180' '1e-3 / (1 + ratio)' \
    '8/4/2' '1-2-3' '.5e+3' '1.2.3' 'log10(exp(ln(2)))' 'sin(x)^2 + cos(x)^2' '((((((a))))))' '2 * (3' '1e309'; do
    printf '%s' "$e" > "$out/expr/$(printf '%s' "$e" | sha1sum | cut -c1-16)"
    n=$((n + 1))
done

# Dictionaries: operators and functions for expressions; the field and variant names of the
# shipped RON files (`name:` and `Name(`) for the loaders.
printf '%s\n' '"+"' '"-"' '"*"' '"/"' '"^"' '"("' '")"' '"pi"' '"sqrt("' '"abs("' '"exp("' '"ln("' \
    '"log10("' '"sin("' '"cos("' '"tan("' '"e-"' '"e+"' '"1e308"' '"5e-324"' > "$out/expr.dict"
cat "$models"/*.ron "$models"/*/*.ron | grep -oE '[A-Za-z_][A-Za-z0-9_]*(:|\()' | sort -u \
    | sed -E 's/^(.*)$/"\1"/' > "$out/ron.dict"
printf '%s\n' '"1e308"' '"-0"' '"1e-320"' '"18446744073709551615"' '"NaN"' '"inf"' '"extends"' \
    '"Include"' >> "$out/ron.dict"

echo "seeded: $(ls "$out/model" | wc -l) models, $(ls "$out/study" | wc -l) studies, $(ls "$out/expr" | wc -l) expressions"
