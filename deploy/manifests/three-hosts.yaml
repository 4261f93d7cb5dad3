# Three machines (deploy/netns-demo.sh makes them as network namespaces on one machine):
#   sim    the world: simulator and renderer (the renderer's frames stay on this machine's
#          side of the wire only as CameraImage messages to the fusion);
#   model  the correction path: language encoder, attention fusion, corrector;
#   study  the human side and the records: instructor, trust tracker, recorder, and the study.
# DDS discovers peers by unicast to the addresses below (no multicast). On each machine:
#   h2r launch --manifest three-hosts.yaml --host <group> --logs /var/log/h2r --out /srv/h2r/recordings
# and on "study":
#   h2r launch --manifest three-hosts.yaml --host study --print-cyclonedds > /etc/h2r/study.xml
#   CYCLONEDDS_URI=file:///etc/h2r/study.xml h2r study --no-launch --out /srv/h2r/study
domain: 0
cyclonedds: unicast
hosts:
  sim:   {address: 10.99.0.1}
  model: {address: 10.99.0.2}
  study: {address: 10.99.0.3}
services:
  - {service: simulator, host: sim}
  - {service: renderer, host: sim}
  - {service: language-encoder, host: model}
  - {service: attention-fusion, host: model}
  - {service: corrector, host: model}
  - {service: instructor, host: study}
  - {service: trust-tracker, host: study}
  - {service: recorder, host: study}
