# Three machines (docs/deploy.md): the operator's sleeve host, the operator
# station (router, interpreter, recorder, status) and a robot host.
# This is a `sleevelink up` manifest (sleevelink/manifest.py) with a host on every
# agent; deploy/render.py turns it into each host's configs, manifest and units:
#   python deploy/render.py deploy/hosts/three-hosts.yaml --out build/deploy
name: field-day
namespace: sleevelink
hosts:                       # name -> the address the others reach it at
  sleeve-host: 192.168.50.11
  station: 192.168.50.10
  robot-host: 192.168.50.21
router:
  host: station
  kind: zenohd               # or embedded (`sleevelink router`) where zenohd is not installed
  port: 7447
tls:
  dir: /etc/sleevelink/tls   # deploy/tls/make-certs.sh output, copied to every host
config_dir: /etc/sleevelink/zenoh
operators: [station]         # people at the station: status, e-stop
agents:
  - {service: sleeve, id: sleeve-1, host: sleeve-host, args: [--source, sim, --pitch-edges, "-60"]}
  - {service: interpreter, id: interp-1, host: station, args: [--sleeve, sleeve-1]}
  - {service: record, id: recorder, host: station, args: [--out, /var/lib/sleevelink/field-day.mcap]}
  - {service: robot, id: rover1, host: robot-host, args: [rover]}
  - {service: robot, id: arm1, host: robot-host, args: [arm]}
  - {service: robot, id: hand1, host: robot-host, args: [hand]}
