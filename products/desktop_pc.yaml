# A desktop PC of the kind used in robotic PC-disassembly studies, lying on its side on the
# work table in front of a UR5 with an eye-in-hand camera. Poses are in the robot base frame
# (m, rad); every item frame has z up, so the goal camera looks straight down at it.
format: disasm-product/1
name: Desktop PC
tools:
  - {id: screwdriver, name: Electric screwdriver, change_cost: 3.0, standoff: 0.25, yaw: 0.0}
  - {id: gripper, name: Parallel gripper, change_cost: 2.0, standoff: 0.3, yaw: 0.0}
  - {id: suction, name: Suction cup, change_cost: 1.5, standoff: 0.28, yaw: 0.0}
  - {id: pry_tool, name: Pry tool, change_cost: 2.5, standoff: 0.27, yaw: 0.0}
components:
  - {id: side_cover, name: Side cover, pose: {xyz: [0.49, 0.11, 0.16], rpy: [0, 0, -1.5708]}}
  - {id: top_panel, name: Top panel, pose: {xyz: [0.52, 0.07, 0.13], rpy: [0, 0, -1.5708]}}
  - {id: front_bezel, name: Front bezel, pose: {xyz: [0.45, 0.07, 0.12], rpy: [0, 0, -1.5708]}}
  - {id: chassis, name: Chassis, pose: {xyz: [0.50, 0.11, 0.0], rpy: [0, 0, -1.5708]}}
  - {id: motherboard, name: Motherboard, pose: {xyz: [0.50, 0.12, 0.04], rpy: [0, 0, -1.5708]}}
  - {id: cpu, name: CPU, pose: {xyz: [0.51, 0.10, 0.05], rpy: [0, 0, -1.5708]}}
  - {id: heatsink, name: CPU heatsink, pose: {xyz: [0.51, 0.10, 0.08], rpy: [0, 0, -1.5708]}}
  - {id: cpu_fan, name: CPU fan, pose: {xyz: [0.51, 0.10, 0.11], rpy: [0, 0, -1.5708]}}
  - {id: cmos_battery, name: CMOS battery, pose: {xyz: [0.46, 0.15, 0.05], rpy: [0, 0, -1.5708]}}
  - {id: ram1, name: RAM module 1, pose: {xyz: [0.53, 0.14, 0.07], rpy: [0, 0, -1.5708]}}
  - {id: ram2, name: RAM module 2, pose: {xyz: [0.54, 0.14, 0.07], rpy: [0, 0, -1.5708]}}
  - {id: gpu, name: Graphics card, pose: {xyz: [0.45, 0.12, 0.07], rpy: [0, 0, -1.5708]}}
  - {id: wifi_card, name: Wi-Fi card, pose: {xyz: [0.44, 0.15, 0.06], rpy: [0, 0, -1.5708]}}
  - {id: psu, name: Power supply, pose: {xyz: [0.53, 0.16, 0.08], rpy: [0, 0, -1.5708]}}
  - {id: psu_cable, name: PSU cable bundle, pose: {xyz: [0.53, 0.17, 0.10], rpy: [0, 0, -1.5708]}}
  - {id: sata_cable, name: SATA cable, pose: {xyz: [0.47, 0.08, 0.09], rpy: [0, 0, -1.5708]}}
  - {id: optical_drive, name: Optical drive, pose: {xyz: [0.44, 0.07, 0.09], rpy: [0, 0, -1.5708]}}
  - {id: cage, name: Drive cage, pose: {xyz: [0.46, 0.05, 0.06], rpy: [0, 0, -1.5708]}}
  - {id: hdd, name: Hard disk drive, pose: {xyz: [0.47, 0.05, 0.07], rpy: [0, 0, -1.5708]}}
  - {id: case_fan, name: Case fan, pose: {xyz: [0.535, 0.09, 0.06], rpy: [0, 0, -1.5708]}}
  - {id: io_shield, name: I/O shield, pose: {xyz: [0.52, 0.18, 0.04], rpy: [0, 0, -1.5708]}}
fasteners:
  - {id: side_screw1, name: Side cover screw 1, fastens: [side_cover, chassis], costs: {screwdriver: 2.0},
     pose: {xyz: [0.515, 0.155, 0.16], rpy: [0, 0, -1.5708]}}
  - {id: side_screw2, name: Side cover screw 2, fastens: [side_cover, chassis], costs: {screwdriver: 2.0},
     pose: {xyz: [0.515, 0.065, 0.16], rpy: [0, 0, -1.5708]}}
  - {id: top_screw1, name: Top panel screw 1, fastens: [top_panel, chassis], costs: {screwdriver: 2.0},
     pose: {xyz: [0.525, 0.05, 0.13], rpy: [0, 0, -1.5708]}}
  - {id: top_screw2, name: Top panel screw 2, fastens: [top_panel, chassis], costs: {screwdriver: 2.0},
     pose: {xyz: [0.525, 0.09, 0.13], rpy: [0, 0, -1.5708]}}
  - {id: mobo_screw1, name: Motherboard screw 1, fastens: [motherboard, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.45, 0.08, 0.04], rpy: [0, 0, -1.5708]}}
  - {id: mobo_screw2, name: Motherboard screw 2, fastens: [motherboard, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.545, 0.08, 0.04], rpy: [0, 0, -1.5708]}}
  - {id: mobo_screw3, name: Motherboard screw 3, fastens: [motherboard, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.45, 0.16, 0.04], rpy: [0, 0, -1.5708]}}
  - {id: mobo_screw4, name: Motherboard screw 4, fastens: [motherboard, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.545, 0.16, 0.04], rpy: [0, 0, -1.5708]}}
  - {id: heatsink_clip1, name: Heatsink clip 1, fastens: [heatsink, motherboard], costs: {pry_tool: 1.0, gripper: 1.8},
     pose: {xyz: [0.49, 0.10, 0.07], rpy: [0, 0, -1.5708]}}
  - {id: heatsink_clip2, name: Heatsink clip 2, fastens: [heatsink, motherboard], costs: {pry_tool: 1.0, gripper: 1.8},
     pose: {xyz: [0.53, 0.10, 0.07], rpy: [0, 0, -1.5708]}}
  - {id: fan_screw1, name: Fan screw 1, fastens: [cpu_fan, heatsink], costs: {screwdriver: 1.0},
     pose: {xyz: [0.50, 0.09, 0.11], rpy: [0, 0, -1.5708]}}
  - {id: fan_screw2, name: Fan screw 2, fastens: [cpu_fan, heatsink], costs: {screwdriver: 1.0},
     pose: {xyz: [0.52, 0.11, 0.11], rpy: [0, 0, -1.5708]}}
  - {id: gpu_screw, name: Graphics card screw, fastens: [gpu, chassis], costs: {screwdriver: 1.2},
     pose: {xyz: [0.435, 0.13, 0.07], rpy: [0, 0, -1.5708]}}
  - {id: wifi_screw, name: Wi-Fi card screw, fastens: [wifi_card, motherboard], costs: {screwdriver: 1.0},
     pose: {xyz: [0.435, 0.16, 0.06], rpy: [0, 0, -1.5708]}}
  - {id: psu_screw1, name: PSU screw 1, fastens: [psu, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.535, 0.18, 0.08], rpy: [0, 0, -1.5708]}}
  - {id: psu_screw2, name: PSU screw 2, fastens: [psu, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.535, 0.14, 0.08], rpy: [0, 0, -1.5708]}}
  - {id: odd_screw, name: Optical drive screw, fastens: [optical_drive, chassis], costs: {screwdriver: 1.2},
     pose: {xyz: [0.44, 0.05, 0.09], rpy: [0, 0, -1.5708]}}
  - {id: cage_screw1, name: Drive cage screw 1, fastens: [cage, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.45, 0.03, 0.06], rpy: [0, 0, -1.5708]}}
  - {id: cage_screw2, name: Drive cage screw 2, fastens: [cage, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.48, 0.03, 0.06], rpy: [0, 0, -1.5708]}}
  - {id: hdd_screw1, name: HDD screw 1, fastens: [hdd, cage], costs: {screwdriver: 1.2},
     pose: {xyz: [0.46, 0.06, 0.07], rpy: [0, 0, -1.5708]}}
  - {id: hdd_screw2, name: HDD screw 2, fastens: [hdd, cage], costs: {screwdriver: 1.2},
     pose: {xyz: [0.48, 0.06, 0.07], rpy: [0, 0, -1.5708]}}
  - {id: fan_case_screw, name: Case fan screw, fastens: [case_fan, chassis], costs: {screwdriver: 1.0},
     pose: {xyz: [0.54, 0.10, 0.06], rpy: [0, 0, -1.5708]}}
subassemblies:
  - {id: mobo_asm, name: Motherboard assembly, members: [motherboard, cpu, cmos_battery, cooler_asm, heatsink_clip1, heatsink_clip2],
     pose: {xyz: [0.50, 0.12, 0.04], rpy: [0, 0, -1.5708]}}
  - {id: cooler_asm, name: CPU cooler, members: [heatsink, cpu_fan, fan_screw1, fan_screw2],
     pose: {xyz: [0.51, 0.10, 0.09], rpy: [0, 0, -1.5708]}}
  - {id: drive_cage_asm, name: Drive cage assembly, members: [cage, hdd, hdd_screw1, hdd_screw2],
     pose: {xyz: [0.465, 0.05, 0.065], rpy: [0, 0, -1.5708]}}
unions:
  # the shell
  - {between: [side_cover, chassis], kind: contact, costs: {gripper: 1.0, suction: 0.8}}
  - {between: [top_panel, chassis], kind: contact, costs: {gripper: 1.2, suction: 0.9}}
  - {between: [front_bezel, chassis], kind: contact, costs: {gripper: 0.8, pry_tool: 0.6}}
  # what the shell closes; the RAM can be reached through the side cover or the top panel
  - {between: [side_cover, motherboard], kind: closure, costs: {gripper: 0.3}}
  - {between: [side_cover, gpu], kind: closure, costs: {gripper: 0.3}}
  - {between: [side_cover, ram1], kind: closure, route: side, costs: {gripper: 0.2}}
  - {between: [top_panel, ram1], kind: closure, route: top, costs: {gripper: 0.2}}
  - {between: [side_cover, ram2], kind: closure, route: side, costs: {gripper: 0.2}}
  - {between: [top_panel, ram2], kind: closure, route: top, costs: {gripper: 0.2}}
  - {between: [front_bezel, optical_drive], kind: closure, costs: {gripper: 0.2}}
  # the board and what is plugged into it
  - {between: [motherboard, chassis], kind: contact, costs: {gripper: 1.5}}
  - {between: [motherboard, io_shield], kind: closure, costs: {gripper: 0.3, pry_tool: 0.2}}
  - {between: [ram1, motherboard], kind: contact, costs: {gripper: 0.6, pry_tool: 0.5}}
  - {between: [ram2, motherboard], kind: contact, costs: {gripper: 0.6, pry_tool: 0.5}}
  - {between: [gpu, motherboard], kind: contact, costs: {gripper: 1.0, pry_tool: 0.9}}
  - {between: [gpu, chassis], kind: contact, costs: {gripper: 0.5}}
  - {between: [wifi_card, motherboard], kind: contact, costs: {gripper: 0.5}}
  - {between: [cpu, motherboard], kind: contact, costs: {gripper: 0.8, suction: 0.5}}
  - {between: [heatsink, cpu], kind: contact, costs: {gripper: 0.7, pry_tool: 0.6}}
  - {between: [heatsink, cpu], kind: closure, costs: {gripper: 0.2}}
  - {between: [cpu_fan, heatsink], kind: contact, costs: {gripper: 0.5}}
  - {between: [cmos_battery, motherboard], kind: contact, costs: {pry_tool: 0.4, gripper: 0.9}}
  # power, cables, drives and fans
  - {between: [psu, chassis], kind: contact, costs: {gripper: 1.8}}
  - {between: [psu_cable, psu], kind: contact, costs: {gripper: 0.4}}
  - {between: [psu_cable, motherboard], kind: contact, costs: {gripper: 0.6}}
  - {between: [sata_cable, hdd], kind: contact, costs: {gripper: 0.3}}
  - {between: [sata_cable, motherboard], kind: contact, costs: {gripper: 0.3}}
  - {between: [optical_drive, chassis], kind: contact, costs: {gripper: 1.2}}
  - {between: [cage, chassis], kind: contact, costs: {gripper: 1.0}}
  - {between: [hdd, cage], kind: contact, costs: {gripper: 0.8, suction: 0.7}}
  - {between: [case_fan, chassis], kind: contact, costs: {gripper: 0.7}}
  - {between: [io_shield, chassis], kind: contact, costs: {pry_tool: 0.5, gripper: 1.0}}
robot: {urdf: ur5, tip_frame: tool0, home: [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0],
        hand_eye: {xyz: [0, 0, 0.05], rpy: [0, 0, 0]}}
camera: {fx: 800, fy: 800, cx: 320, cy: 240, width: 640, height: 480}
servo: {enabled: true, gain: 1.0, dt: 0.04, max_iterations: 1000, tolerance: 0.5,
        interaction: current, k_r: 0.5, k_v: 0.5, weight: 0.05}
planner: {initial_tool: null}
