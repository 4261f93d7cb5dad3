<?xml version="1.0" encoding="UTF-8"?>
<!-- Several machines, unicast discovery, no multicast: the template of
     `h2r launch --manifest FILE --host GROUP` for manifests with `cyclonedds: unicast`.
     h2r launch fills in the two placeholders below, the group's own address (the interface
     DDS uses) and one Peer element per host group of the manifest, then hands the result to
     the services it starts through CYCLONEDDS_URI (`h2r launch ... --print-cyclonedds` prints
     it, for `h2r study --no-launch` or for a hand-written deployment).

     Unicast discovery needs ParticipantIndex auto (the default, none, gives every participant
     a random port that peers cannot guess): each participant takes the lowest free index on
     its machine and peers probe the ports of indices 0..MaxAutoParticipantIndex of every peer
     address, so the range must cover the processes of the busiest machine (8 services, the
     study, replay and tools). The peers must be reachable on UDP ports 7400 + 250 * domain
     onwards (firewalls). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="@H2R_ADDRESS@"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
      <Peers>
@H2R_PEERS@
      </Peers>
    </Discovery>
    <Internal>
      <SocketReceiveBufferSize min="default"/>
      <Watermarks>
        <WhcHigh>4MB</WhcHigh>
      </Watermarks>
    </Internal>
    <Tracing>
      <Verbosity>warning</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
  </Domain>
</CycloneDDS>
