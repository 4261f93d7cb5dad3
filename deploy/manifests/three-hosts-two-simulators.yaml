# Three hosts, two simulators and two renderers on the sim host: each renderer draws the
# episodes whose id hashes to its shard (--shard K/N), and the study hands each episode to the
# least loaded simulator. The scaling table in the README ("Throughput").
#   sudo deploy/netns-demo.sh --manifest deploy/manifests/three-hosts-two-simulators.yaml
domain: 0
cyclonedds: unicast
hosts:
  sim:   {address: 10.99.0.1}
  model: {address: 10.99.0.2}
  study: {address: 10.99.0.3}
services:
  - {service: simulator, host: sim}
  - {service: simulator, host: sim}
  - {service: renderer, host: sim, args: [--shard, 0/2]}
  - {service: renderer, host: sim, args: [--shard, 1/2]}
  - {service: language-encoder, host: model}
  - {service: attention-fusion, host: model}
  - {service: corrector, host: model}
  - {service: instructor, host: study}
  - {service: trust-tracker, host: study}
  - {service: recorder, host: study}
