# The gateway and the virtual ECU on the host's vcan0:
#   sudo ip link add dev vcan0 type vcan && sudo ip link set vcan0 up
#   podman-compose -f docker/compose.yaml up    (or: docker compose -f docker/compose.yaml up)
# For a real bus drop the ecu service, set --bus socketcan:can0 and bring can0 up on the host
# (configs/systemd/roadest-can-link@.service shows the commands).
services:
  gateway:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: localhost/roadest-can:latest
    network_mode: host  # SocketCAN interfaces live in the host's network namespace
    command: ["--config", "/etc/roadest-can/gateway.yaml", "--bus", "socketcan:vcan0"]
    volumes:
      - ../configs/gateway.yaml:/etc/roadest-can/gateway.yaml:ro
      - gateway-state:/var/lib/roadest-can
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    restart: on-failure
    stop_grace_period: 10s
    depends_on:
      - ecu

  ecu:
    image: localhost/roadest-can:latest
    network_mode: host
    entrypoint: ["roadest-can", "ecu"]
    command: ["--scenario", "/etc/roadest-can/scenarios/paper.yaml", "--bus", "socketcan:vcan0"]
    volumes:
      - ../configs/scenarios:/etc/roadest-can/scenarios:ro
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    healthcheck:
      disable: true  # the health file belongs to the gateway
    restart: on-failure

volumes:
  gateway-state:
