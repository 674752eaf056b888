"""A ground station written with pymavlink, against doorstep's autopilot-side
endpoint (SimVehicleServer) at 127.0.0.1:PORT.

It checks what a PX4 would answer: the heartbeat (quadrotor, PX4), offboard
refused before any setpoint, accepted once setpoints stream, arming acked,
the heartbeat's custom mode and armed flag, and LOCAL_POSITION_NED flowing.
Each observation is printed as one JSON line; the Rust test asserts on them.
Exit status 0 when every step got an answer, 1 (with the reason) otherwise.

usage: gcs_pymavlink.py PORT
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


def fail(why):
    say(event="fail", reason=why)
    sys.exit(1)


def ack_for(m, command, timeout=3.0):
    end = time.time() + timeout
    while time.time() < end:
        msg = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
        if msg is not None and msg.command == command:
            return msg.result
    fail(f"no COMMAND_ACK for command {command}")


def main():
    port = int(sys.argv[1])
    m = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=255, source_component=190
    )
    m.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
    if hb is None:
        fail("no heartbeat from the endpoint")
    sysid = hb.get_srcSystem()
    say(event="heartbeat", type=hb.type, autopilot=hb.autopilot, base_mode=hb.base_mode,
        custom_mode=hb.custom_mode, sysid=sysid, compid=hb.get_srcComponent(),
        stx=hb.get_msgbuf()[0])

    def set_offboard():
        m.mav.command_long_send(sysid, 1, mavlink.MAV_CMD_DO_SET_MODE, 0,
                                mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0, 0, 0, 0, 0)
        return ack_for(m, mavlink.MAV_CMD_DO_SET_MODE)

    say(event="offboard_before_setpoints", result=set_offboard())

    # Stream position setpoints (hold 30 m up at the origin) at 20 Hz for 1 s.
    frames = 0
    for i in range(20):
        m.mav.set_position_target_local_ned_send(
            i * 50, sysid, 1, mavlink.MAV_FRAME_LOCAL_NED, 0x09F8,
            0.0, 0.0, -30.0, 0, 0, 0, 0, 0, 0, 0.0, 0)
        msg = m.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=2)
        if msg is not None:
            frames += 1
        time.sleep(0.05)
    say(event="local_position_frames", count=frames)
    say(event="offboard_after_setpoints", result=set_offboard())

    m.mav.command_long_send(sysid, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                            1, 0, 0, 0, 0, 0, 0)
    say(event="arm", result=ack_for(m, mavlink.MAV_CMD_COMPONENT_ARM_DISARM))
    m.mav.command_long_send(sysid, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                            0, 0, 0, 0, 0, 0, 0)
    say(event="disarm_in_air", result=ack_for(m, mavlink.MAV_CMD_COMPONENT_ARM_DISARM))

    end = time.time() + 3
    while time.time() < end:
        # Keep the stream up (the endpoint is in lockstep: each setpoint is a step).
        m.mav.set_position_target_local_ned_send(
            0, sysid, 1, mavlink.MAV_FRAME_LOCAL_NED, 0x09F8,
            0.0, 0.0, -30.0, 0, 0, 0, 0, 0, 0, 0.0, 0)
        hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1)
        if hb is not None and hb.get_srcSystem() == sysid:
            say(event="heartbeat_after", base_mode=hb.base_mode, custom_mode=hb.custom_mode,
                system_status=hb.system_status)
            return
    fail("no heartbeat after arming")


if __name__ == "__main__":
    main()
