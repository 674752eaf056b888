"""An autopilot-side peer written with pymavlink, for doorstep's companion
(MavlinkVehicle) to fly: it announces itself as a PX4 quadrotor, acknowledges
every COMMAND_LONG with MAV_RESULT_ACCEPTED, and answers each
SET_POSITION_TARGET_LOCAL_NED with one lockstep frame (ATTITUDE, then
LOCAL_POSITION_NED with time_boot_ms 50 ms later than the last).

Every command and setpoint received is printed as one JSON line with every
field pymavlink decoded, so that the Rust test compares them field by field.
It serves for SECONDS (the test kills it when done).

usage: autopilot_pymavlink.py PORT SECONDS
"""
import json
import os
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink


def say(**kw):
    print(json.dumps(kw), flush=True)


def main():
    port, seconds = int(sys.argv[1]), float(sys.argv[2])
    m = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{port}", source_system=1, source_component=1
    )
    say(event="listening", port=port)
    boot_ms = 0
    custom_mode = (4 << 16) | (3 << 24)
    after_mode = None
    last_hb = 0.0
    end = time.time() + seconds
    while time.time() < end:
        msg = m.recv_match(blocking=True, timeout=0.1)
        if msg is None:
            continue
        if time.time() - last_hb > 0.5:
            m.mav.heartbeat_send(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                 mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                                 | mavlink.MAV_MODE_FLAG_SAFETY_ARMED,
                                 custom_mode, mavlink.MAV_STATE_ACTIVE)
            last_hb = time.time()
        kind = msg.get_type()
        if kind == "COMMAND_LONG":
            say(event="command", src_system=msg.get_srcSystem(),
                src_component=msg.get_srcComponent(), stx=msg.get_msgbuf()[0],
                **msg.to_dict())
            if msg.command == mavlink.MAV_CMD_DO_SET_MODE:
                custom_mode = (int(msg.param2) << 16) | (int(msg.param3) << 24)
                after_mode = True
            m.mav.command_ack_send(msg.command, mavlink.MAV_RESULT_ACCEPTED)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            say(event="setpoint", handed_over=after_mode is not None,
                src_system=msg.get_srcSystem(), src_component=msg.get_srcComponent(),
                stx=msg.get_msgbuf()[0], **msg.to_dict())
            boot_ms += 50
            m.mav.attitude_send(boot_ms, 0.0, 0.0, 1.5707964, 0.0, 0.0, 0.0)
            m.mav.local_position_ned_send(boot_ms, 0.0, 0.0, -30.0, 0.0, 0.0, 0.0)
    say(event="timeout")


if __name__ == "__main__":
    main()
