<?xml version="1.0" encoding="UTF-8"?>
<!-- Loopback only: every participant on this machine, no multicast, nothing leaves the host.
     The default for tests and studies (h2r launch / h2r study set CYCLONEDDS_URI to this file
     unless it is already set). Unicast discovery needs ParticipantIndex auto; the index range
     must cover every process of a study (8 services, the study, replay and tools). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
      <!-- A 230 KB camera frame goes out as 4 fragments instead of 172 (the default is 1344 B),
           to each of its 4 readers: a few % less CPU per study episode (4 and 8 % in two paired
           runs; docs/results.md, "Cost per episode"). Loopback only: on a
           real network multi-host.xml keeps fragments within the MTU. -->
      <FragmentSize>62000B</FragmentSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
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
