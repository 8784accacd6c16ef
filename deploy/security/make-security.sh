#!/usr/bin/env bash
# Makes what a secured Foresight fleet needs (DDS-Security: PKI-DH authentication, per-topic access
# control, AES-GCM encryption; docs/distributed.md "Security"):
#   OUT/ca.pem, OUT/ca.key            the fleet's CA (identity and permissions CA; keep ca.key offline)
#   OUT/ROLE/cert.pem, OUT/ROLE/key.pem   an identity per role: learner, actor, monitor, evaluator
#   OUT/governance.p7s                governance.xml signed by the CA (openssl smime)
#   OUT/permissions.p7s               the grants of every role, signed by the CA:
#       learner   publishes weights, schedule, checkpoints, checkpoint data, learner, status;
#                 subscribes transitions, episodes, learner, checkpoint requests
#       actor     publishes transitions, episodes, status, av_view; subscribes weights, schedule, learner,
#                 watch_request
#       monitor   publishes watch_request (its page asks an actor for an AV's view); subscribes every
#                 foresight/ topic
#       evaluator publishes checkpoint requests, status; subscribes checkpoint data, checkpoints, learner
# Point processes at OUT with FORESIGHT_SECURITY=OUT (each takes its role's identity). Copy OUT
# without ca.key to every host (an actor host needs only ca.pem, the .p7s files and actor/).
# Usage: make-security.sh OUT [--days N]   (an existing OUT is refused: certificates are not replaced silently)
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
OUT=${1:?usage: make-security.sh OUT [--days N]}
DAYS=3650
if [ "${2:-}" = "--days" ]; then DAYS=${3:?--days needs a number}; fi
case $DAYS in ''|*[!0-9]*) echo "make-security: --days must be a positive integer, not '$DAYS'" >&2; exit 2 ;; esac
if [ -e "$OUT/ca.pem" ]; then
  echo "make-security: $OUT already holds a CA (ca.pem); remove it or choose another directory" >&2
  exit 2
fi
command -v openssl > /dev/null || { echo "make-security: openssl is missing (apt-get install openssl)" >&2; exit 1; }
mkdir -p "$OUT"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
ec() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1" 2> /dev/null; chmod 600 "$1"; }

ec "$OUT/ca.key"
openssl req -new -x509 -key "$OUT/ca.key" -out "$OUT/ca.pem" -days "$DAYS" -sha256 \
  -subj "/C=ES/O=Foresight/CN=Foresight fleet CA" -addext "basicConstraints=critical,CA:TRUE" \
  -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature"
ROLES="learner actor monitor evaluator"
for role in $ROLES; do
  mkdir -p "$OUT/$role"
  ec "$OUT/$role/key.pem"
  openssl req -new -key "$OUT/$role/key.pem" -out "$tmp/$role.csr" -subj "/C=ES/O=Foresight/CN=$role"
  printf 'basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature,keyAgreement\n' > "$tmp/ext"
  openssl x509 -req -in "$tmp/$role.csr" -CA "$OUT/ca.pem" -CAkey "$OUT/ca.key" -CAcreateserial \
    -CAserial "$tmp/ca.srl" -out "$OUT/$role/cert.pem" -days "$DAYS" -sha256 -extfile "$tmp/ext" 2> /dev/null
done

not_before=$(date -u -d "-1 day" +%Y-%m-%dT%H:%M:%S)  # a day of slack for hosts whose clocks differ
not_after=$(date -u -d "+$DAYS days" +%Y-%m-%dT%H:%M:%S)
topics() {  # topics publish|subscribe PARTITION NAME...: one <publish>/<subscribe> block ("" : the default partition)
  local kind=$1 partition=$2
  shift 2
  printf '          <%s><topics>' "$kind"
  for t in "$@"; do printf '<topic>foresight/%s</topic>' "$t"; done
  printf '</topics>'
  if [ -n "$partition" ]; then printf '<partitions><partition>%s</partition></partitions>' "$partition"; fi
  printf '</%s>\n' "$kind"
}
# transitions and episodes travel in the partition of the learner instance they are for
# (common/dds.hpp, net::learner_partition): the learner's subscriber and the actors' publishers
LEARNER_PARTITION='foresight.learner.*'
grant() {  # grant ROLE "PUBLISHED..." "SUBSCRIBED..." ["PUBLISHED IN LEARNER PARTITIONS..." "SUBSCRIBED IN THEM..."]
  cat << GRANT
    <grant name="foresight_$1">
      <subject_name>CN=$1, O=Foresight, C=ES</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>232</max></id_range></domains>
GRANT
  set -f  # "*" is a topic pattern here, not a file glob
  # shellcheck disable=SC2086
  if [ -n "$2" ]; then topics publish "" $2; fi
  # shellcheck disable=SC2086
  if [ -n "$3" ]; then topics subscribe "" $3; fi
  # shellcheck disable=SC2086
  if [ -n "${4:-}" ]; then topics publish "$LEARNER_PARTITION" $4; fi
  # shellcheck disable=SC2086
  if [ -n "${5:-}" ]; then topics subscribe "$LEARNER_PARTITION" $5; fi
  set +f
  cat << GRANT
      </allow_rule>
      <default>DENY</default>
    </grant>
GRANT
}
{
  echo '<?xml version="1.0" encoding="UTF-8"?>'
  echo '<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"'
  echo '     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">'
  echo '  <permissions>'
  grant learner "weights schedule checkpoints checkpoint_data learner status" \
    "learner checkpoint_request" "" "transitions episodes"
  grant actor "status av_view" "weights schedule learner watch_request" "transitions episodes"
  grant monitor "watch_request" "*"
  grant evaluator "checkpoint_request status" "checkpoint_data checkpoints learner"
  echo '  </permissions>'
  echo '</dds>'
} > "$OUT/permissions.xml"
cp "$HERE/governance.xml" "$OUT/governance.xml"
for doc in governance permissions; do
  openssl smime -sign -in "$OUT/$doc.xml" -text -out "$OUT/$doc.p7s" -signer "$OUT/ca.pem" -inkey "$OUT/ca.key"
done
echo "make-security: CA, identities ($ROLES), signed governance and permissions in $OUT (valid $DAYS days)"
