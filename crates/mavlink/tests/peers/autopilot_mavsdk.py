"""An autopilot-side peer built on MAVSDK (the `mavsdk` wheel's bundled C++
library, configured as ComponentType.AUTOPILOT), for doorstep's companion
(MavlinkVehicle, real-time pacing) to fly.

MAVSDK sends the heartbeat; its ActionServer answers MAV_CMD_DO_SET_MODE and
MAV_CMD_COMPONENT_ARM_DISARM with MAVSDK's own logic; its MavlinkDirectServer
sends LOCAL_POSITION_NED at 10 Hz (MAVSDK encodes it from JSON) and decodes every
SET_POSITION_TARGET_LOCAL_NED and gives its fields as JSON, which this script
prints, one JSON line per message, for the Rust test to compare field by
field. It serves for SECONDS (the test kills it when done).

usage: autopilot_mavsdk.py PORT SECONDS
"""
import json
import sys
import threading
import time

from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action_server import ActionServer, AllowableFlightModes
from mavsdk.plugins.mavlink_direct_server import MavlinkDirectServer, MavlinkMessage

lock = threading.Lock()


def say(**kw):
    with lock:
        print(json.dumps(kw), flush=True)


def main():
    port, seconds = int(sys.argv[1]), float(sys.argv[2])
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
    result = mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    say(event="listening", port=port, result=str(result), version=mavsdk.version())
    component = mavsdk.server_component()
    action = ActionServer(component)
    action.set_armable(True, True)
    action.set_disarmable(True, True)
    action.set_allowable_flight_modes(
        AllowableFlightModes(
            can_auto_mode=True,
            can_guided_mode=True,
            can_stabilize_mode=True,
            can_auto_rtl_mode=True,
            can_auto_takeoff_mode=True,
            can_auto_land_mode=True,
        )
    )
    action.subscribe_arm_disarm(
        lambda res, arm, _: say(event="arm_disarm", result=str(res), arm=bool(arm.arm))
    )
    action.subscribe_flight_mode_change(
        lambda res, mode, _: say(event="flight_mode", result=str(res), mode=str(mode))
    )
    direct = MavlinkDirectServer(component)

    def on_setpoint(msg, _):
        say(event="setpoint", system_id=msg.system_id, component_id=msg.component_id,
            fields=json.loads(msg.fields_json))

    direct.subscribe_message("SET_POSITION_TARGET_LOCAL_NED", on_setpoint)
    end = time.time() + seconds
    start = time.time()
    while time.time() < end:
        fields = {"time_boot_ms": int((time.time() - start) * 1000), "x": 0.0, "y": 0.0,
                  "z": -30.0, "vx": 0.0, "vy": 0.0, "vz": 0.0}
        direct.send_message(MavlinkMessage(message_name="LOCAL_POSITION_NED", system_id=1,
                                           component_id=1, fields_json=json.dumps(fields)))
        time.sleep(0.1)
    say(event="timeout")
    mavsdk.destroy()


if __name__ == "__main__":
    main()
