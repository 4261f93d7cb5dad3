# The correction path as a candidate, for an offline A/B (deploy/ab-offline.sh): a language
# encoder under test, the unchanged attention fusion and corrector, and a recorder. The rest
# of the system comes from a replay of a study's recordings. Change the encoder's args (or
# point `service:` at another build with a config) to try another version.
domain: 0
cyclonedds: loopback
hosts:
  local: {address: 127.0.0.1}
services:
  - {service: language-encoder, host: local, args: [--encoder, bow]}
  - {service: attention-fusion, host: local}
  - {service: corrector, host: local}
  - {service: recorder, host: local}
