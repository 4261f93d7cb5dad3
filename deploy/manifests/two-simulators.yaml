# One machine, two simulators: `h2r study --no-launch --concurrency K` hands each episode to the
# least loaded simulator (EpisodeRequest.simulator_id, each simulator's instance name), so two
# episodes run at once. README "Throughput".
#   h2r launch --manifest deploy/manifests/two-simulators.yaml --host local --out study/recordings
#   h2r study --no-launch --concurrency 2 --out study
domain: 0
cyclonedds: loopback
hosts:
  local: {address: 127.0.0.1}
services:
  - {service: simulator, host: local}
  - {service: simulator, host: local}
  - {service: renderer, host: local}
  - {service: instructor, host: local}
  - {service: language-encoder, host: local}
  - {service: attention-fusion, host: local}
  - {service: corrector, host: local}
  - {service: trust-tracker, host: local}
  - {service: recorder, host: local}
