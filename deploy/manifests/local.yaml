# One host, every agent its own process: `sleevelink up deploy/manifests/local.yaml`.
# Peers on loopback with multicast scouting off; the recorder listens on 7447 and the
# others join it (gossip connects them to each other). `sleevelink status` reads it all.
name: local
namespace: sleevelink
zenoh:
  mode: peer
  connect: [tcp/127.0.0.1:7447]
agents:
  - {service: record, id: rec1, args: [--out, out/recordings], listen: [tcp/127.0.0.1:7447]}
  - {service: robot, id: rover1, args: [rover, --world, field_day.yaml]}
  - {service: robot, id: rover2, args: [rover, --world, field_day.yaml]}
  - {service: robot, id: arm1, args: [arm]}
  - {service: robot, id: hand1, args: [hand]}
  - {service: interpreter, id: i1, args: [--sleeve, s1]}
  - {service: sleeve, id: s1, args: [--source, sim, --pitch-edges, "-60"]}  # the bins biosleeve16 names
