#!/usr/bin/env bash
# Makes one study's DDS Security PKI with openssl (docs/security.md):
#   DIR/identity_ca.pem            the identity CA (its key in DIR/private/, never committed)
#   DIR/permissions_ca.pem         the permissions CA, which signs governance and permissions
#   DIR/governance-authenticated.p7s   every topic and all discovery signed (authenticated)
#   DIR/governance-encrypted.p7s       every topic and all discovery encrypted
#   DIR/<identity>/cert.pem key.pem permissions.p7s   one identity per service, the study
#                                  (h2r study) and replay (h2r replay); permissions.xml is the
#                                  signed document in clear, to read
# Identities and what each may publish and subscribe are the table below (least privilege:
# only the corrector publishes CorrectionCommand, only the simulator the world and the
# outcomes, only the instructor or the console the human's words and trust). A permission
# rule without partitions allows only the default partition, which is the only one the
# project uses.
#
#   deploy/security/make-pki.sh DIR [--days N] [--expired] [--force]
#     --days N    certificates and permissions valid for N days from now (default 365)
#     --expired   make identity certificates that expired yesterday (to see the error)
#     --force     replace an existing PKI in DIR
# Exit status: 0 made, 1 openssl failed, 2 bad usage.
set -euo pipefail

usage() { sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; }
dir=""
days=365
expired=0
force=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --days) days="${2:-}"; shift 2 || { echo "make-pki: --days needs N" >&2; exit 2; } ;;
    --expired) expired=1; shift ;;
    --force) force=1; shift ;;
    -h|--help) usage; exit 0 ;;
    -*) echo "make-pki: unknown option '$1' (--help)" >&2; exit 2 ;;
    *) [[ -z "$dir" ]] || { echo "make-pki: one DIR only (--help)" >&2; exit 2; }; dir="$1"; shift ;;
  esac
done
[[ -n "$dir" ]] || { echo "make-pki: DIR is required (--help)" >&2; exit 2; }
[[ "$days" =~ ^[1-9][0-9]*$ ]] || { echo "make-pki: --days must be a positive integer" >&2; exit 2; }
command -v openssl > /dev/null || { echo "make-pki: openssl not found (deploy/install.sh)" >&2; exit 1; }
if [[ -e "$dir/identity_ca.pem" && $force -eq 0 ]]; then
  echo "make-pki: $dir already holds a PKI (--force replaces it)" >&2
  exit 2
fi

# identity | publishes | subscribes ("*" : every h2r topic). Every service publishes its
# heartbeat (ServiceHeartbeat), which the study and the simulator read to know who is up; the
# recorder reports each file kept or lost on RecordingStatus, which the study reads. A rule
# for a topic that a build lacks grants nothing.
table=(
  "simulator|WorldState EpisodeStatus EpisodeOutcome ServiceHeartbeat|EpisodeRequest Interruption Reminder CorrectionCommand CameraImage ServiceHeartbeat WatchProgress"
  "renderer|CameraImage SegmentationImage ServiceHeartbeat|WorldState EpisodeOutcome"
  "instructor|Reminder HumanAnnotation TrustReport ServiceHeartbeat WatchProgress|EpisodeRequest WorldState CorrectionCommand EpisodeOutcome"
  "console|EpisodeRequest Interruption Reminder HumanAnnotation TrustReport ServiceHeartbeat|EpisodeStatus WorldState CameraImage CorrectionCommand EpisodeOutcome ServiceHeartbeat"
  "language-encoder|ReminderEncoding ServiceHeartbeat|Reminder"
  "attention-fusion|AttentionMap ServiceHeartbeat|ReminderEncoding CameraImage EpisodeOutcome"
  "corrector|CorrectionCommand ServiceHeartbeat|AttentionMap WorldState EpisodeOutcome CameraImage ReminderEncoding"
  "trust-tracker|TrustEstimate ServiceHeartbeat|TrustReport EpisodeOutcome"
  "recorder|ServiceHeartbeat RecordingStatus|*"
  "study|EpisodeRequest ServiceHeartbeat|ServiceHeartbeat RecordingStatus EpisodeRequest EpisodeStatus EpisodeOutcome Reminder HumanAnnotation ReminderEncoding AttentionMap CorrectionCommand TrustReport"
  "replay|*|"
)

mkdir -p "$dir/private"
dir="$(cd "$dir" && pwd)"
chmod 700 "$dir/private"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
log="$work/openssl.log"
run() {  # openssl, quiet unless it fails
  if ! openssl "$@" >> "$log" 2>&1; then
    echo "make-pki: openssl $1 failed:" >&2
    tail -n 5 "$log" >&2
    exit 1
  fi
}

# Dates: certificates through `openssl ca` (explicit start and end), permissions in ISO 8601.
now=$(date -u +%s)
if [[ $expired -eq 1 ]]; then
  start=$((now - 3 * 86400)); end=$((now - 86400))
else
  start=$((now - 3600)); end=$((now + days * 86400))
fi
asn1() { date -u -d "@$1" +%Y%m%d%H%M%SZ; }
iso() { date -u -d "@$1" +%Y-%m-%dT%H:%M:%S; }
perm_start=$(iso $((now - 3600)))
perm_end=$(iso $((now + days * 86400)))

# A CA: an EC P-256 key and a self-signed certificate.
make_ca() {  # name subject
  run ecparam -name prime256v1 -genkey -noout -out "$dir/private/$1.key"
  run req -x509 -new -key "$dir/private/$1.key" -sha256 -days $((days + 1)) \
    -subj "$2" -out "$dir/$1.pem"
}
make_ca identity_ca "/O=H2R-AT/CN=H2R-AT Identity CA"
make_ca permissions_ca "/O=H2R-AT/CN=H2R-AT Permissions CA"
chmod 600 "$dir/private/"*.key

# `openssl ca` for identity certificates, so that the validity is explicit.
mkdir -p "$work/ca/new"
: > "$work/ca/index.txt"
echo 1000 > "$work/ca/serial"
cat > "$work/ca/ca.cnf" <<EOF
[ca]
default_ca = h2r
[h2r]
dir = $work/ca
database = \$dir/index.txt
new_certs_dir = \$dir/new
serial = \$dir/serial
certificate = $dir/identity_ca.pem
private_key = $dir/private/identity_ca.key
default_md = sha256
policy = any
unique_subject = no
copy_extensions = none
[any]
organizationName = supplied
commonName = supplied
EOF

# Governance: the same rules at two protection levels.
governance() {  # kind (SIGN | ENCRYPT)
  cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>$1</discovery_protection_kind>
      <liveliness_protection_kind>$1</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>$1</metadata_protection_kind>
          <data_protection_kind>$1</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
}
for level in authenticated:SIGN encrypted:ENCRYPT; do
  name="${level%%:*}"
  governance "${level##*:}" > "$dir/governance-$name.xml"
  run smime -sign -in "$dir/governance-$name.xml" -text -out "$dir/governance-$name.p7s" \
    -signer "$dir/permissions_ca.pem" -inkey "$dir/private/permissions_ca.key"
done

topics_xml() {  # "A B C" or "*"
  local t
  local -a list
  read -r -a list <<< "$1"
  for t in "${list[@]}"; do
    if [[ "$t" == "*" ]]; then echo "            <topic>h2r/*</topic>"
    else echo "            <topic>h2r/$t</topic>"; fi
  done
}

for row in "${table[@]}"; do
  IFS='|' read -r id pubs subs <<< "$row"
  mkdir -p "$dir/$id"
  subject="/O=H2R-AT/CN=h2r-$id"
  run ecparam -name prime256v1 -genkey -noout -out "$dir/$id/key.pem"
  chmod 600 "$dir/$id/key.pem"
  run req -new -key "$dir/$id/key.pem" -subj "$subject" -out "$work/$id.csr"
  run ca -batch -config "$work/ca/ca.cnf" -notext -startdate "$(asn1 $start)" \
    -enddate "$(asn1 $end)" -in "$work/$id.csr" -out "$dir/$id/cert.pem"
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="h2r-$id">
      <subject_name>CN=h2r-$id,O=H2R-AT</subject_name>
      <validity><not_before>$perm_start</not_before><not_after>$perm_end</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
EOF
    if [[ -n "$pubs" ]]; then
      echo "        <publish>"; echo "          <topics>"; topics_xml "$pubs"
      echo "          </topics>"; echo "        </publish>"
    fi
    if [[ -n "$subs" ]]; then
      echo "        <subscribe>"; echo "          <topics>"; topics_xml "$subs"
      echo "          </topics>"; echo "        </subscribe>"
    fi
    cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } > "$dir/$id/permissions.xml"
  run smime -sign -in "$dir/$id/permissions.xml" -text -out "$dir/$id/permissions.p7s" \
    -signer "$dir/permissions_ca.pem" -inkey "$dir/private/permissions_ca.key"
done

echo "make-pki: $dir: identity and permissions CAs, governance (authenticated, encrypted)," \
     "${#table[@]} identities valid until $(date -u -d "@$end" +%Y-%m-%d)$([[ $expired -eq 1 ]] && echo ' (expired)')"
