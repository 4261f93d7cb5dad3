# The correction path exactly as in a study (the LSTM encoder), for an offline A/B against
# the same recordings: the control that shows a replay reproduces the study's decisions.
domain: 0
cyclonedds: loopback
hosts:
  local: {address: 127.0.0.1}
services:
  - {service: language-encoder, host: local}
  - {service: attention-fusion, host: local}
  - {service: corrector, host: local}
  - {service: recorder, host: local}
