#!/usr/bin/env bash
# Browser test of the HTML report. Headless Chromium loads the report of
# the bundled data, a probe script measures every plot in the live page (layout box of
# each <svg>, its drawn content and data paths), and a full-page screenshot is taken.
#
# Usage: report_browser_test.sh PIEZOTUNE_BINARY SOURCE_DIR OUTPUT_DIR
# Exit codes: 0 pass, 1 fail, 77 skipped (chromium or gnuplot absent; CTest SKIP_RETURN_CODE).
# Leaves OUTPUT_DIR/report.html, report.png (the screenshot) and probe.txt for a human.
#
# The bundled pipeline: the model identified from the bundled records (data/*.csv, as
# in data/README.md), the gain table tuned for tests/report/data/paper_spec_v1.json
# (tests/report/data/paper_spec_tuned.json, see its README), the spec, and every bundled
# record. Override with PIEZOTUNE_REPORT_MODEL / PIEZOTUNE_REPORT_GAINS.
set -euo pipefail

bin=$1
src=$2
out=$3

chromium=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$chromium" ]; then
  echo "SKIP: chromium not installed (scripts/install_deps.sh installs it)"
  exit 77
fi
if ! command -v gnuplot > /dev/null; then
  echo "SKIP: gnuplot not installed (scripts/install_deps.sh installs it)"
  exit 77
fi

gains=${PIEZOTUNE_REPORT_GAINS:-$src/tests/report/data/paper_spec_tuned.json}
spec=$src/tests/report/data/paper_spec_v1.json
fit_records=("$src/data/step_5V_100kHz.csv" "$src/data/sine_10V_0.1Hz.csv" "$src/data/sine_10V_1Hz.csv")
held_out=("$src/data/heldout_sine_7V_0.5Hz.csv" "$src/data/heldout_chirp_5V_10Hz-1kHz.csv")
width=1300  # [px] of the browser window: two plots side by side
mkdir -p "$out"
rm -f "$out/report.html" "$out/report.png" "$out/probe.txt" "$out/probe.html" "$out/dom.html" \
  "$out/identified_model.json"
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT

fail() {
  echo "FAIL: $*"
  exit 1
}

# Headless Chromium, offline and quiet: no network services, a fresh profile.
browse() {
  timeout 120 "$chromium" --headless --no-sandbox --disable-gpu --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --disable-default-apps --disable-extensions --hide-scrollbars \
    --user-data-dir="$profile" --virtual-time-budget=10000 "$@" 2> "$out/chromium.log"
}

# identify -> model.json; then the report of model, tuned gains, spec and records.
identify_args=()
for f in "${fit_records[@]}"; do identify_args+=(--data "$f"); done
for f in "${held_out[@]}"; do identify_args+=(--validate "$f"); done
model=${PIEZOTUNE_REPORT_MODEL:-$out/identified_model.json}
if [ -z "${PIEZOTUNE_REPORT_MODEL:-}" ]; then
  "$bin" identify "${identify_args[@]}" --structure joint --out "$model" > "$out/identify.txt" ||
    fail "identify failed: $(tail -3 "$out/identify.txt")"
fi
data_args=()
for f in "${fit_records[@]}" "${held_out[@]}"; do data_args+=(--data "$f"); done
"$bin" report --quiet --sensitivity --model "$model" --gains "$gains" --spec "$spec" "${data_args[@]}" \
  --out "$out/report.html" || fail "report failed"

# The probe: the report itself has no script; a copy gets one that runs after load and
# writes its measurements into the page, which --dump-dom then prints.
probe_script='<script>
window.addEventListener("load", function () {
  var lines = [];
  var figures = document.querySelectorAll("figure.plot");
  lines.push("figures " + figures.length);
  lines.push("declared " + document.body.dataset.plots);
  lines.push("frf-figures " + document.querySelectorAll("#frf figure.plot svg").length);
  figures.forEach(function (figure, i) {
    var svg = figure.querySelector("svg");
    if (!svg) { lines.push("plot " + i + " no-svg"); return; }
    var box = svg.getBoundingClientRect();
    var content = svg.getBBox();
    var longest = 0;
    svg.querySelectorAll("g[id*=gnuplot_plot_] path").forEach(function (p) {
      longest = Math.max(longest, (p.getAttribute("d") || "").length);
    });
    var points = svg.querySelectorAll("g[id*=gnuplot_plot_] use").length;
    var title = (svg.querySelector("title") || {}).textContent || "";
    lines.push("plot " + i + " box " + Math.round(box.width) + "x" + Math.round(box.height) +
               " content " + Math.round(content.width) + "x" + Math.round(content.height) +
               " attr " + svg.getAttribute("width") + "x" + svg.getAttribute("height") +
               " data-path " + longest + " points " + points + " title " + title);
  });
  lines.push("height " + document.documentElement.scrollHeight);
  var pre = document.createElement("pre");
  pre.id = "probe";
  pre.textContent = lines.join(String.fromCharCode(10));
  document.body.appendChild(pre);
});
</script>'
[ "$(tail -n 1 "$out/report.html")" = "</body></html>" ] || fail "the report does not end with </body></html>"
{ head -n -1 "$out/report.html"; printf '%s\n</body></html>\n' "$probe_script"; } > "$out/probe.html"
browse --window-size="$width,1000" --dump-dom "file://$(realpath "$out/probe.html")" > "$out/dom.html" || fail "chromium --dump-dom failed: $(tail -3 "$out/chromium.log")"
sed -n '/<pre id="probe">/,/<\/pre>/p' "$out/dom.html" | sed -e 's/<pre id="probe">//' -e 's/<\/pre>.*//' \
  > "$out/probe.txt"
[ -s "$out/probe.txt" ] || fail "the probe did not run (no <pre id=probe> in the DOM)"
cat "$out/probe.txt"

figures=$(awk '$1 == "figures" { print $2 }' "$out/probe.txt")
declared=$(awk '$1 == "declared" { print $2 }' "$out/probe.txt")
[ -n "$figures" ] && [ "$figures" -gt 0 ] || fail "no plots in the page"
[ "$figures" = "$declared" ] || fail "$figures figures in the page, the report declares $declared"
# Every plot: a laid-out box of at least 300x150 px, drawn content of at least 200x100,
# width/height attributes, and data drawn: a line of a few points (a path d of >= 20
# characters) or at least 10 markers.
awk '$1 == "plot" {
       split($4, box, "x"); split($6, content, "x"); split($8, attr, "x");
       if ($3 != "box" || box[1] < 300 || box[2] < 150 || content[1] < 200 || content[2] < 100 ||
           attr[1] + 0 <= 0 || attr[2] + 0 <= 0 || ($10 < 20 && $12 < 10)) { print "bad plot: " $0; bad = 1 }
     }
     END { exit bad }' "$out/probe.txt" || fail "a plot did not render"
plots_ok=$(awk '$1 == "plot"' "$out/probe.txt" | wc -l)
[ "$plots_ok" = "$figures" ] || fail "measured $plots_ok plots of $figures"
# The Frequency response section: the chirp's Bode plot (magnitude and phase panels) and
# its coherence at least, rendered and measured like every plot above.
frf_figures=$(awk '$1 == "frf-figures" { print $2 }' "$out/probe.txt")
[ -n "$frf_figures" ] && [ "$frf_figures" -ge 2 ] || fail "${frf_figures:-no} FRF plots (expected the chirp's Bode and coherence)"
for title in "heldout_chirp_5V_10Hz-1kHz.csv: frequency response, measured and modelled" \
  "heldout_chirp_5V_10Hz-1kHz.csv: coherence"; do
  grep -qF "title $title" "$out/probe.txt" || fail "no plot titled '$title'"
done
# The Sensitivity section (--sensitivity): one Bode chart of S and T per gain-table column.
for column in 1Hz 10Hz 30Hz step; do
  title="$column: sensitivity and complementary sensitivity"
  grep -qF "title $title" "$out/probe.txt" || fail "no plot titled '$title'"
done

# Screenshot of the whole page at the same width (height from the probe, capped where
# Chromium's surface ends) of the report as it is, without the probe.
height=$(awk '$1 == "height" { print $2 }' "$out/probe.txt")
[ "$height" -gt 16000 ] && height=16000
browse --window-size="$width,$height" --screenshot="$out/report.png" "file://$(realpath "$out/report.html")" \
  > /dev/null || fail "chromium --screenshot failed: $(tail -3 "$out/chromium.log")"
[ -s "$out/report.png" ] || fail "no screenshot written"
signature=$(head -c 8 "$out/report.png" | od -An -tx1 | tr -d ' \n')
[ "$signature" = "89504e470d0a1a0a" ] || fail "the screenshot is not a PNG"
png_width=$((16#$(od -An -tx1 -j16 -N4 "$out/report.png" | tr -d ' \n')))
png_height=$((16#$(od -An -tx1 -j20 -N4 "$out/report.png" | tr -d ' \n')))
[ "$png_width" -eq "$width" ] && [ "$png_height" -eq "$height" ] ||
  fail "screenshot is ${png_width}x${png_height}, expected ${width}x$height"
echo "PASS: $figures plots rendered; screenshot $out/report.png (${png_width}x${png_height})"
