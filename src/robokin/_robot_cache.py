"""The built-in robot files (robots/*.toml) as tomllib parses them, so that loading one by name
needs no TOML parser, and each one's forward kinematics as plain Python, so that ``robokin fk``
needs no NumPy (robokin.builtin_fk). Made by ``python -m robokin.robotfile``
(robokin.robotfile.write_built_in_cache): do not edit. A file is read from here only while its
fingerprint (size, CRC-32, Adler-32 of its text) is the one below; an edited file is parsed."""

# ruff: noqa: E501
# fmt: off
from collections.abc import Callable, Sequence
from math import cos, sin
from typing import Any


def _omx() -> dict[str, Any]:
    return {'robot': {'name': 'omx', 'description': 'ROBOTIS OpenMANIPULATOR-X (4 joints + gripper, DYNAMIXEL XM430-W350-T)'}, 'base': {'xyz': [0.0, 0.0, 0.017]}, 'joint': [{'name': 'joint1', 'xyz': [0.012, 0.0, 0.0], 'axis': [0, 0, 1], 'lower': '-pi', 'upper': 'pi', 'velocity': 4.8, 'acceleration': 8.0}, {'name': 'joint2', 'xyz': [0.0, 0.0, 0.0595], 'axis': [0, 1, 0], 'lower': -1.5, 'upper': 1.5, 'velocity': 4.8, 'acceleration': 8.0}, {'name': 'joint3', 'xyz': [0.024, 0.0, 0.128], 'axis': [0, 1, 0], 'lower': -1.5, 'upper': 1.4, 'velocity': 4.8, 'acceleration': 8.0}, {'name': 'joint4', 'xyz': [0.124, 0.0, 0.0], 'axis': [0, 1, 0], 'lower': -1.7, 'upper': 1.97, 'velocity': 4.8, 'acceleration': 8.0}], 'tool': {'name': 'end_effector_link', 'xyz': [0.126, 0.0, 0.0]}, 'poses': {'home': [0.0, -1.0, 1.0, 0.0], 'zero': [0.0, 0.0, 0.0, 0.0]}, 'gripper': {'joint': 'gripper_left_joint', 'lower': -0.01, 'upper': 0.019, 'velocity': 0.05}, 'dh': {'base': {'xyz': [0.012, 0.0, 0.0]}, 'tool': {'rpy': ['pi/2', 0, 0]}, 'row': [{'joint': 'joint1', 'theta': 0.0, 'd': 0.0595, 'a': 0.0, 'alpha': '-pi/2'}, {'joint': 'joint2', 'theta': -1.3854483767992019, 'd': 0.0, 'a': 0.13023056476879766, 'alpha': 0.0}, {'joint': 'joint3', 'theta': 1.3854483767992019, 'd': 0.0, 'a': 0.124, 'alpha': 0.0}, {'joint': 'joint4', 'theta': 0.0, 'd': 0.0, 'a': 0.126, 'alpha': 0.0}]}, 'hardware': {'dynamixel': {'protocol': 2.0, 'baudrate': 1000000, 'ids': {'joint1': 11, 'joint2': 12, 'joint3': 13, 'joint4': 14, 'gripper': 15}, 'model': 'XM430-W350-T', 'joint_operating_mode': 3, 'gripper_operating_mode': 5, 'gripper_current': 200}}, 'shape': [{'name': 'servo1', 'link': 'base', 'type': 'box', 'size': [0.0465, 0.0285, 0.034], 'xyz': [0.0, 0.0, 0.0], 'source': 'XM430-W350 body 46.5 x 28.5 x 34 mm, horn up; link1.stl x -23.25..23.25, y -14.25..14.25, z 0..34 (horn to 40.4) mm above the table'}, {'name': 'horn1', 'link': 'base', 'type': 'cylinder', 'radius': 0.0098, 'length': 0.0064, 'xyz': [0.012, 0.0, 0.0202], 'source': "servo 1's horn on its top face: link1.stl x 2.2..21.8, z 34..40.4 mm (on joint1's axis)"}, {'name': 'bracket2', 'link': 'joint1', 'type': 'box', 'size': [0.028, 0.037, 0.00525], 'xyz': [0.0, 0.0, 0.021625], 'source': "bracket on servo 1's horn: link2.stl (mesh at z + 19 mm) bottom plate x -14..14, y -18.5..18.5, z 0..5.25 mm"}, {'name': 'servo2', 'link': 'joint1', 'type': 'box', 'size': [0.0285, 0.034, 0.0465], 'xyz': [0.0, 0.0, 0.0475], 'source': 'XM430-W350 body 28.5 x 34 x 46.5 mm, standing, horn axis (joint2) 11.25 mm below its top; link2.stl x -14.25..14.25, y -17..17, z 24.25..70.75 mm'}, {'name': 'guide2', 'link': 'joint1', 'type': 'cylinder', 'radius': 0.0235, 'length': 0.0332, 'xyz': [0.0, 0.0, 0.0595], 'rpy': ['pi/2', 0.0, 0.0], 'source': "arc of r 23.5 mm around servo 2's horn end in link2.stl (y -16.6..16.6 mm), bounded by a cylinder on joint2's axis"}, {'name': 'bracket3', 'link': 'joint2', 'type': 'cylinder', 'radius': 0.02, 'length': 0.052, 'rpy': ['pi/2', 0.0, 0.0], 'source': "U bracket clamping servo 2's horn and idler: link3.stl side discs r 20 mm at y -26..-17.7 and 17.7..26 mm"}, {'name': 'frame3', 'link': 'joint2', 'type': 'box', 'size': [0.023, 0.04, 0.0824], 'xyz': [0.0, 0.0, 0.0662], 'source': "link frame from the bracket to servo 3: link3.stl x -11.5..11.5, y -20..20, z 25..107.4 mm (the bracket's cross plate is 52 mm wide)"}, {'name': 'plate3', 'link': 'joint2', 'type': 'box', 'size': [0.046, 0.038, 0.0064], 'xyz': [0.012, 0.0, 0.1105], 'source': 'plate under servo 3: link3.stl x -11..35, y -19..19, z 107.3..113.7 mm'}, {'name': 'servo3', 'link': 'joint2', 'type': 'box', 'size': [0.0465, 0.034, 0.0285], 'xyz': [0.012, 0.0, 0.128], 'source': 'XM430-W350 body 46.5 x 34 x 28.5 mm, lying along the arm, horn axis (joint3, x 24 mm) 11.25 mm from its front; link3.stl x -11.25..35.25, z 113.75..142.25 mm'}, {'name': 'guide3', 'link': 'joint2', 'type': 'cylinder', 'radius': 0.0235, 'length': 0.0332, 'xyz': [0.024, 0.0, 0.128], 'rpy': ['pi/2', 0.0, 0.0], 'source': "arc of r 23.5 mm around servo 3's horn end in link3.stl (to x 47.35, z 151.5 mm), bounded by a cylinder on joint3's axis"}, {'name': 'bracket4', 'link': 'joint3', 'type': 'cylinder', 'radius': 0.02, 'length': 0.0526, 'rpy': ['pi/2', 0.0, 0.0], 'source': "U bracket on servo 3's horn and idler: link4.stl side discs r 20 mm at y -26.3..-17.5 and 17.5..26.3 mm"}, {'name': 'frame4', 'link': 'joint3', 'type': 'box', 'size': [0.0648, 0.04, 0.028], 'xyz': [0.0564, 0.0, 0.0], 'source': 'cross plate and link frame to servo 4: link4.stl x 24..88.8, y -20..20 (plate -26.3..26.3), z -14..14 mm'}, {'name': 'servo4', 'link': 'joint3', 'type': 'box', 'size': [0.0465, 0.034, 0.0285], 'xyz': [0.112, 0.0, 0.0], 'source': 'XM430-W350 body 46.5 x 34 x 28.5 mm, lying along the arm, horn axis (joint4, x 124 mm) 11.25 mm from its front; link4.stl x 88.75..135.25 mm'}, {'name': 'guide4', 'link': 'joint3', 'type': 'cylinder', 'radius': 0.0235, 'length': 0.0332, 'xyz': [0.124, 0.0, 0.0], 'rpy': ['pi/2', 0.0, 0.0], 'source': "arc of r 23.5 mm around servo 4's horn end in link4.stl (to x 147.3 mm), bounded by a cylinder on joint4's axis"}, {'name': 'bracket5', 'link': 'joint4', 'type': 'cylinder', 'radius': 0.02, 'length': 0.052, 'rpy': ['pi/2', 0.0, 0.0], 'source': "U bracket on servo 4's horn and idler: link5.stl side discs r 20 mm at y -26..-17.55 and 17.55..26 mm"}, {'name': 'plate5', 'link': 'joint4', 'type': 'box', 'size': [0.011, 0.05, 0.0465], 'xyz': [0.0235, 0.0, 0.012], 'source': "the bracket's cross plate and ears: link5.stl x 18..29, y -25..25, z -11.25..35.25 mm"}, {'name': 'gripper_servo', 'link': 'joint4', 'type': 'box', 'size': [0.034, 0.0285, 0.0465], 'xyz': [0.046, 0.0, 0.012], 'source': 'XM430-W350 body 34 x 28.5 x 46.5 mm, standing, horn forward at z 0 (11.25 mm above its bottom); link5.stl x 29..63, y -14.25..14.25, z -11.25..35.25 mm'}, {'name': 'gripper_frame', 'link': 'joint4', 'type': 'box', 'size': [0.0305, 0.0386, 0.05105], 'xyz': [0.05175, 0.0, 0.014275], 'source': 'the frame around the gripper servo: link5.stl x 36.5..67, y -19.3..19.3, z -11.25..39.8 mm'}, {'name': 'gripper_base', 'link': 'joint4', 'type': 'box', 'size': [0.031, 0.0336, 0.01175], 'xyz': [0.052, 0.0, -0.017125], 'source': 'wedge under the gripper servo: link5.stl x 36.5..67.5, y -16.8..16.8, z -23..-11.25 mm'}, {'name': 'gripper_rail', 'link': 'joint4', 'type': 'box', 'size': [0.0074, 0.1286, 0.036], 'xyz': [0.0647, 0.0, 0.0], 'source': 'the rail the fingers slide on: link5.stl x 61..68.4, y -64.3..64.3, z -18..18 mm (its thin gussets to the servo are left out)'}, {'name': 'finger_palm', 'link': 'finger', 'type': 'box', 'size': [0.003, 0.0386, 0.058], 'xyz': [-0.0428, 0.0193, 0.0], 'source': 'the palm plate: gripper_left_palm.stl x 0..3, y -12.15..27.6 (finger frame y 0..38.6), z -29..29 mm; the two meet when closed'}, {'name': 'finger_carriage', 'link': 'finger', 'type': 'box', 'size': [0.0431, 0.0214, 0.058], 'xyz': [-0.04585, 0.0279, 0.0], 'source': "the carriage on the rail and the blade's root ribs: gripper_left_palm.stl x -23.1..20, y 6.2..27.6, z -29..29 mm"}, {'name': 'finger', 'link': 'finger', 'type': 'box', 'size': [0.062, 0.01, 0.03], 'xyz': [-0.0103, 0.016, 0.0], 'source': 'the finger blade: gripper_left_palm.stl x 3..65 (to 20.7 mm beyond the tool point), y 0..10 (its inner face 11 mm outside the finger frame), z -15..15 mm'}], 'inertial': [{'link': 'base', 'mass': 0.079119962, 'com': [0.00030876154, 0.0, -0.01712176461], 'inertia': [1.2505234e-05, 2.1898364e-05, 1.9267361e-05, 0.0, -1.7855208e-07, 0.0], 'source': "ROBOTIS open_manipulator_x_arm.urdf.xacro, link1 (com z - 0.017: robokin's base frame is at joint1's height)"}, {'link': 'joint1', 'mass': 0.098406837, 'com': [-0.0003018487, 0.00054043684, 0.047433464], 'inertia': [3.4543422e-05, 3.2689329e-05, 1.885032e-05, -1.6031095e-08, -3.8375155e-07, 2.8511935e-08], 'source': 'ROBOTIS open_manipulator_x_arm.urdf.xacro, link2 (servo 2 and its bracket)'}, {'link': 'joint2', 'mass': 0.13850917, 'com': [0.010308393, 0.00037743363, 0.10170197], 'inertia': [0.00033055381, 0.00034290447, 6.0346498e-05, -9.7940978e-08, -3.8505711e-05, -1.5717516e-06], 'source': 'ROBOTIS open_manipulator_x_arm.urdf.xacro, link3 (the long link and servo 3)'}, {'link': 'joint3', 'mass': 0.13274562, 'com': [0.09090959, 0.00038929816, 0.00022413279], 'inertia': [3.0654178e-05, 0.00024230292, 0.00025155057, -1.2764155e-06, -2.6874417e-07, 1.155955e-08], 'source': 'ROBOTIS open_manipulator_x_arm.urdf.xacro, link4 (the short link and servo 4)'}, {'link': 'joint4', 'mass': 0.14327573, 'com': [0.044206755, 3.6839985e-07, 0.0089142216], 'inertia': [8.0870749e-05, 7.5980465e-05, 9.3127351e-05, 0.0, -1.0157896e-06, 0.0], 'source': 'ROBOTIS open_manipulator_x_arm.urdf.xacro, link5 (the wrist bracket and the gripper servo, ID 15)'}, {'link': 'joint4', 'mass': 0.001, 'com': [0.0817, 0.021, 0.0], 'inertia': [1e-06, 1e-06, 1e-06, 0.0, 0.0, 0.0], 'source': 'ROBOTIS open_manipulator_x_arm.urdf.xacro, gripper_left_link (lumped into link5 at its joint origin)'}, {'link': 'joint4', 'mass': 0.001, 'com': [0.0817, -0.021, 0.0], 'inertia': [1e-06, 1e-06, 1e-06, 0.0, 0.0, 0.0], 'source': 'ROBOTIS open_manipulator_x_arm.urdf.xacro, gripper_right_link (lumped into link5 at its joint origin)'}], 'servo': {'model': 'XM430-W350', 'stall_torque': 4.1, 'no_load_speed': 4.817108735504349, 'supply_voltage': 12.0, 'pulses_per_turn': 4096, 'p_gain': 800, 'i_gain': 0, 'd_gain': 0, 'pwm_limit': 885, 'gear_ratio': 353.5, 'armature': 0.0062481125, 'friction': 0.1, 'damping': 0.0, 'control_rate': 100.0, 'latency': 1, 'sources': {'model': 'ROBOTIS OpenMANIPULATOR-X: DYNAMIXEL XM430-W350-T on IDs 11 to 15', 'stall_torque': 'XM430-W350 e-Manual: 4.1 N m at 12.0 V (2.3 A); 3.8 N m at 11.1 V, 4.8 N m at 14.8 V', 'no_load_speed': 'XM430-W350 e-Manual: 46 rpm at 12.0 V', 'supply_voltage': 'OpenMANIPULATOR-X specification: 12 V supply', 'pulses_per_turn': 'XM430-W350 e-Manual: resolution 4096 pulses per turn', 'p_gain': 'control table Position P Gain (84), factory value 800; K_P = P / 128', 'i_gain': 'control table Position I Gain (82), factory value 0; K_I = I / 65536', 'd_gain': 'control table Position D Gain (80), factory value 0; K_D = D / 16', 'pwm_limit': 'control table PWM Limit (36), factory value 885 (full duty)', 'gear_ratio': 'XM430-W350 e-Manual: 353.5 : 1', 'armature': "estimate: a coreless motor of this size has a rotor of about 0.5 g cm^2 (5e-8 kg m^2), times the gear ratio squared; the gear train's own inertia is left out", 'friction': 'estimate: about 2.5 % of the stall torque, the order of what a back-driven 353:1 spur train resists with; no datasheet value', 'damping': 'none besides the back-EMF (the torque-speed line)', 'control_rate': 'robokin streams goals at 100 Hz', 'latency': 'one command cycle from the host to the servo acting on it'}}}


def _omx_fk(q: Sequence[float]) -> tuple[float, ...]:
    """T_world_tool of omx at q, its 16 entries row-major (robokin.chain_codegen.tool_frame)."""
    q0, q1, q2, q3 = q
    c0 = cos(q0)
    s0 = sin(q0)
    t0 = -s0
    c1 = cos(q1)
    s1 = sin(q1)
    t2 = 0.024 * c1 + 0.128 * s1
    t3 = -0.024 * s1 + 0.128 * c1 + 0.0595
    t4 = q1 + q2
    t5 = cos(t4)
    t6 = sin(t4)
    t8 = 0.124 * t5 + t2
    t9 = -0.124 * t6 + t3
    t10 = t4 + q3
    t11 = cos(t10)
    t12 = sin(t10)
    t13 = -t12
    t14 = 0.126 * t11 + t8
    t15 = -0.126 * t12 + t9
    t16 = c0 * t11
    t17 = c0 * t12
    t18 = s0 * t11
    t19 = s0 * t12
    t20 = c0 * t14 + 0.012
    t21 = s0 * t14
    t22 = t15 + 0.017
    return (t16, t0, t17, t20, t18, c0, t19, t21, t13, 0.0, t11, t22, 0.0, 0.0, 0.0, 1.0,)


def _omx_pitch(q: Sequence[float]) -> float:
    """The tool pitch of omx at q, not yet wrapped: pitch0 + sum(sigma_k q_k)."""
    return -0.0 + 1.0 * q[1] + 1.0 * q[2] + 1.0 * q[3]


def _ur5e() -> dict[str, Any]:
    return {'robot': {'name': 'ur5e', 'description': 'Universal Robots UR5e (6 joints, published DH parameters)', 'kinematics': 'dh'}, 'joint': [{'name': 'shoulder_pan_joint', 'lower': '-2*pi', 'upper': '2*pi', 'velocity': 'pi', 'acceleration': 4.0}, {'name': 'shoulder_lift_joint', 'lower': '-2*pi', 'upper': '2*pi', 'velocity': 'pi', 'acceleration': 4.0}, {'name': 'elbow_joint', 'lower': '-pi', 'upper': 'pi', 'velocity': 'pi', 'acceleration': 4.0}, {'name': 'wrist_1_joint', 'lower': '-2*pi', 'upper': '2*pi', 'velocity': 'pi', 'acceleration': 4.0}, {'name': 'wrist_2_joint', 'lower': '-2*pi', 'upper': '2*pi', 'velocity': 'pi', 'acceleration': 4.0}, {'name': 'wrist_3_joint', 'lower': '-2*pi', 'upper': '2*pi', 'velocity': 'pi', 'acceleration': 4.0}], 'tool': {'name': 'tool0'}, 'poses': {'home': [0.0, '-pi/2', 0.0, '-pi/2', 0.0, 0.0], 'zero': [0, 0, 0, 0, 0, 0]}, 'dh': {'row': [{'joint': 'shoulder_pan_joint', 'd': 0.1625, 'alpha': 'pi/2'}, {'joint': 'shoulder_lift_joint', 'a': -0.425}, {'joint': 'elbow_joint', 'a': -0.3922}, {'joint': 'wrist_1_joint', 'd': 0.1333, 'alpha': 'pi/2'}, {'joint': 'wrist_2_joint', 'd': 0.0997, 'alpha': '-pi/2'}, {'joint': 'wrist_3_joint', 'd': 0.0996}]}, 'shape': [{'name': 'base', 'link': 'base', 'type': 'cylinder', 'radius': 0.0755, 'length': 0.0991, 'xyz': [0.0, 0.0, 0.04955], 'source': 'base.stl: r 75.5 mm, z 0..99.1 mm (datasheet footprint Ø 149 mm)'}, {'name': 'shoulder', 'link': 'shoulder_pan_joint', 'type': 'cylinder', 'radius': 0.06, 'length': 0.1354, 'xyz': [0.0, 0.0, 0.0038], 'source': "shoulder.stl: the base joint's housing, r 60 mm, z -63.9..71.5 mm about the shoulder height (162.5 mm)"}, {'name': 'shoulder_housing', 'link': 'shoulder_lift_joint', 'type': 'cylinder', 'radius': 0.0606, 'length': 0.1497, 'xyz': [0.0, 0.0, 0.135], 'source': "upperarm.stl: the shoulder joint's housing on its axis, r 60.6 mm, 60.2..209.9 mm along it"}, {'name': 'upper_arm', 'link': 'shoulder_lift_joint', 'type': 'capsule', 'radius': 0.0425, 'length': 0.425, 'xyz': [-0.2125, 0.0, 0.138], 'rpy': [0.0, 'pi/2', 0.0], 'source': 'the upper arm tube from the shoulder to the elbow axis (a2 = 425 mm): Ø 85 mm estimated, 138 mm along the shoulder axis (ur_description shoulder_offset)'}, {'name': 'elbow_housing_upper', 'link': 'shoulder_lift_joint', 'type': 'cylinder', 'radius': 0.0606, 'length': 0.1497, 'xyz': [-0.425, 0.0, 0.135], 'source': "upperarm.stl: the elbow joint's outer half on the elbow axis, r 60.6 mm, 60.2..209.9 mm along it"}, {'name': 'elbow_housing', 'link': 'elbow_joint', 'type': 'cylinder', 'radius': 0.0602, 'length': 0.0944, 'xyz': [0.0, 0.0, 0.0132], 'source': "forearm.stl: the elbow joint's inner half, r 60.2 mm, -33.4..60.4 mm along the elbow axis"}, {'name': 'forearm', 'link': 'elbow_joint', 'type': 'capsule', 'radius': 0.0375, 'length': 0.3922, 'xyz': [-0.1961, 0.0, 0.007], 'rpy': [0.0, 'pi/2', 0.0], 'source': 'the forearm tube from the elbow to the wrist 1 axis (a3 = 392.2 mm): Ø 75 mm estimated, 7 mm along the elbow axis (ur_description elbow_offset)'}, {'name': 'wrist1_housing_fore', 'link': 'elbow_joint', 'type': 'cylinder', 'radius': 0.045, 'length': 0.11, 'xyz': [-0.3922, 0.0, 0.00545], 'source': "forearm.stl: the end of the forearm on the wrist 1 axis, r 45 mm (51.6 mm with the tube's end), -49.5..60.4 mm along it"}, {'name': 'wrist1', 'link': 'wrist_1_joint', 'type': 'cylinder', 'radius': 0.0394, 'length': 0.1122, 'xyz': [0.0, 0.0, -0.0175], 'source': 'wrist1.stl: the wrist 1 housing on its axis, r 39.4 mm, -73.6..38.6 mm along it'}, {'name': 'wrist2_housing', 'link': 'wrist_1_joint', 'type': 'cylinder', 'radius': 0.0394, 'length': 0.1099, 'xyz': [0.0, 0.00135, 0.0], 'rpy': ['pi/2', 0.0, 0.0], 'source': 'wrist1.stl: the wrist 2 housing across it, r 39.4 mm, y -53.6..56.3 mm'}, {'name': 'wrist2', 'link': 'wrist_2_joint', 'type': 'cylinder', 'radius': 0.0394, 'length': 0.0852, 'xyz': [0.0, 0.0, -0.0035], 'source': 'wrist2.stl: the wrist 2 housing on its axis, r 39.4 mm, -46.1..39.1 mm along it'}, {'name': 'wrist3_housing', 'link': 'wrist_2_joint', 'type': 'cylinder', 'radius': 0.0394, 'length': 0.1098, 'xyz': [0.0, -0.0018, 0.0], 'rpy': ['pi/2', 0.0, 0.0], 'source': 'wrist2.stl: the wrist 3 housing across it, r 39.4 mm, y -56.7..53.1 mm'}, {'name': 'wrist3', 'link': 'wrist_3_joint', 'type': 'cylinder', 'radius': 0.0376, 'length': 0.0459, 'xyz': [0.0, 0.0, -0.02285], 'source': 'wrist3.stl: the tool flange, r 37.6 mm, 45.8 mm deep behind the tool frame'}], 'collision': {'allow': [['base', 'shoulder_housing', 'the shoulder housing turns 2.8 mm above the base housing at every joint value (both are round about the axes that move them)']]}}


def _ur5e_fk(q: Sequence[float]) -> tuple[float, ...]:
    """T_world_tool of ur5e at q, its 16 entries row-major (robokin.chain_codegen.tool_frame)."""
    q0, q1, q2, q3, q4, q5 = q
    c0 = cos(q0)
    s0 = sin(q0)
    t0 = -s0
    c1 = cos(q1)
    s1 = sin(q1)
    t2 = 6.123233995736766e-17 * s1
    t4 = -0.425 * c1
    t5 = -0.425 * t2
    t6 = -0.425 * s1
    t7 = q1 + q2
    t8 = cos(t7)
    t9 = sin(t7)
    t11 = 6.123233995736766e-17 * t9
    t13 = -0.3922 * t8 + t4
    t14 = -0.3922 * t11 + t5 + -0.1333
    t15 = -0.3922 * t9 + t6 + 8.162270916317109e-18
    t16 = t7 + q3
    t17 = cos(t16)
    t18 = sin(t16)
    t20 = 6.123233995736766e-17 * t18
    t21 = 6.123233995736766e-17 * t17
    t22 = -6.123233995736766e-17 * t18
    t23 = 6.123233995736766e-17 * t21 + -1.0
    t24 = -t21 + -6.123233995736766e-17
    t25 = 6.123233995736766e-17 * t17 + 6.123233995736766e-17
    t26 = -t17 + 3.749399456654644e-33
    t27 = 0.0997 * t18 + t13
    t28 = -0.0997 * t21 + t14 + -6.1048642937495555e-18
    t29 = -0.0997 * t17 + t15 + 3.73815125828468e-34
    c4 = cos(q4)
    s4 = sin(q4)
    t30 = -s4
    t31 = t17 * c4 + t22 * s4
    t32 = t17 * t30 + t22 * c4
    t33 = t20 * c4 + t23 * s4
    t34 = t20 * t30 + t23 * c4
    t35 = t18 * c4 + t25 * s4
    t36 = t18 * t30 + t25 * c4
    t37 = 6.123233995736766e-17 * t32 + -t18
    t38 = t32 + 6.123233995736766e-17 * t18
    t39 = 6.123233995736766e-17 * t34 + -t24
    t40 = t34 + 6.123233995736766e-17 * t24
    t41 = 6.123233995736766e-17 * t36 + -t26
    t42 = t36 + 6.123233995736766e-17 * t26
    t43 = 0.0996 * t32 + 6.098741059753818e-18 * t18 + t27
    t44 = 0.0996 * t34 + 6.098741059753818e-18 * t24 + t28
    t45 = 0.0996 * t36 + 6.098741059753818e-18 * t26 + t29
    c5 = cos(q5)
    s5 = sin(q5)
    t46 = -s5
    t47 = t31 * c5 + t37 * s5
    t48 = t31 * t46 + t37 * c5
    t49 = t33 * c5 + t39 * s5
    t50 = t33 * t46 + t39 * c5
    t51 = t35 * c5 + t41 * s5
    t52 = t35 * t46 + t41 * c5
    t53 = c0 * t47 + t0 * t49
    t54 = c0 * t48 + t0 * t50
    t55 = c0 * t38 + t0 * t40
    t56 = s0 * t47 + c0 * t49
    t57 = s0 * t48 + c0 * t50
    t58 = s0 * t38 + c0 * t40
    t59 = c0 * t43 + t0 * t44
    t60 = s0 * t43 + c0 * t44
    t61 = t45 + 0.1625
    return (t53, t54, t55, t59, t56, t57, t58, t60, t51, t52, t42, t61, 0.0, 0.0, 0.0, 1.0,)


#: file name -> ((size, CRC-32, Adler-32) of its text, its parsed TOML)
FILES = {
    'omx.toml': ((14483, 3835124740, 4266110462), _omx),
    'ur5e.toml': ((5529, 3853759185, 1783940822), _ur5e),
}

#: file name -> (joint names, revolute?, (lower, upper) bounds, tool name, fk, pitch before wrapping
#: or None): robokin.builtin_fk.Entry
KINEMATICS: dict[str, tuple[tuple[str, ...], tuple[bool, ...], tuple[tuple[float, float], ...], str, Callable[[Sequence[float]], tuple[float, ...]], Callable[[Sequence[float]], float] | None]] = {
    'omx.toml': (('joint1', 'joint2', 'joint3', 'joint4'), (True, True, True, True), ((-3.141592654589793, 3.141592654589793), (-1.500000001, 1.500000001), (-1.500000001, 1.400000001), (-1.700000001, 1.970000001)), 'end_effector_link', _omx_fk, _omx_pitch),
    'ur5e.toml': (('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint', 'wrist_2_joint', 'wrist_3_joint'), (True, True, True, True, True, True), ((-6.283185308179586, 6.283185308179586), (-6.283185308179586, 6.283185308179586), (-3.141592654589793, 3.141592654589793), (-6.283185308179586, 6.283185308179586), (-6.283185308179586, 6.283185308179586), (-6.283185308179586, 6.283185308179586)), 'tool0', _ur5e_fk, None),
}
