#!/usr/bin/env bash
# Crashes among the human drivers (docs/scenarios.md): per scenario and behaviour mix, the share of
# episodes with an HV-only crash (two HVs, or an HV and an obstacle, no AV involved) when every AV
# is a careful driver (`foresight-sim run --policy idm`: a conservative IDM/MOBIL vehicle), and
# for reference C (%) of always-IDLE AVs with the mixed behaviour. Prints a Markdown table.
# Usage: bash deploy/hv-crash-table.sh [before | EXTRA_JSON]
#   before: the values before the fixes (highway-env's: IDM brake clip 6 m/s^2, IDM may reverse,
#   IDM sees the current lane only, merge road ending 150 m after the merge lane, no right of way
#   in the roundabout and exits from either ring lane, junction cars yielding inside the intersection).
#   EXTRA_JSON: {"<scenario>": {key: value}} merged into each scenario's section. Environment: BUILD (build), EPISODES (100),
#   SEED (1000: episode e uses seed SEED+e), SCENARIOS, BEHAVIOURS.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
EPISODES=${EPISODES:-100}
SEED=${SEED:-1000}
SCENARIOS=${SCENARIOS:-"highway merge exit intersection roundabout"}
BEHAVIOURS=${BEHAVIOURS:-"mixed aggressive moderate conservative"}
EXTRA=${1:-"{}"}
if [ "$EXTRA" = before ]; then
  b='"idm_brake_limit_m_per_s2": 6, "idm_no_reverse": false, "idm_look_past_lane_end": false'
  EXTRA="{\"highway\": {$b}, \"merge\": {$b, \"downstream_length\": 150}, \"exit\": {$b}, \"intersection\": {$b, \"committed_keep_going\": false}, \"roundabout\": {$b, \"right_of_way\": false, \"exit_from_outer_lane\": false}}"
fi
SIM=$BUILD/actors/foresight-sim
[ -x "$SIM" ] || { echo "hv-crash-table: $SIM not built (cmake --build $BUILD --target foresight-sim)" >&2; exit 1; }
echo "$EXTRA" | jq -e 'type == "object"' > /dev/null || { echo "hv-crash-table: EXTRA_KEYS_JSON must be a JSON object {\"<scenario>\": {key: value}}" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# summary FIELD POLICY SCENARIO BEHAVIOUR: one field (hv_only_crash, C) of foresight-sim's summary line
summary() {
  local field=$1 policy=$2 s=$3 b=$4
  jq -n --arg s "$s" --arg b "$b" --argjson extra "$EXTRA" '{($s): ({behaviour: $b} + ($extra[$s] // {}))}' > "$tmp/cfg.json"
  "$SIM" run --scenario "$s" --seed "$SEED" --episodes "$EPISODES" --policy "$policy" --config "$tmp/cfg.json" |
    sed -n "s/^summary .* $field=\([0-9.]*\)%.*/\1/p"
}

header="| scenario |"
rule="|---|"
for b in $BEHAVIOURS; do header="$header HV-only % ($b) |"; rule="$rule---|"; done
echo "$header C % idle (mixed) |"
echo "$rule---|"
for s in $SCENARIOS; do
  line="| $s |"
  for b in $BEHAVIOURS; do line="$line $(summary hv_only_crash idm "$s" "$b") |"; done
  echo "$line $(summary C idle "$s" mixed) |"
done
echo
echo "$EPISODES episodes per cell from seed $SEED; extra keys: $EXTRA"
