# Every service on this machine, DDS on loopback: what `h2r study` launches by itself.
#   build/bin/h2r launch --manifest deploy/manifests/one-host.yaml --host local --logs /tmp/h2r-logs
#   build/bin/h2r study --no-launch
domain: 0
cyclonedds: loopback
hosts:
  local: {address: 127.0.0.1}
services:
  - {service: simulator, host: local}
  - {service: renderer, host: local}
  - {service: instructor, host: local}
  - {service: language-encoder, host: local}
  - {service: attention-fusion, host: local}
  - {service: corrector, host: local}
  - {service: trust-tracker, host: local}
  - {service: recorder, host: local}
