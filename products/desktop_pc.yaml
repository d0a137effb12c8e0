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
# Geometry (SPEC §6): `disasm infer products/desktop_pc.yaml` gives exactly the 32 unions
# and the fasteners' fastens below, with no difference. The layout is schematic, flattened
# onto the chassis tray (meshes/desktop_pc_chassis.stl, made by
# assemblies/make_desktop_pc_chassis.py: the tray and two posts carrying the side cover), so
# that what the hand-written unions say holds for the shapes:
# - the motherboard comes out upwards and only the side cover is above it: what plugs into
#   it (CPU, RAM, GPU, cards, battery, cables) touches its edges rather than sitting on it,
#   because a part on top would close it, which the unions do not say;
# - the side cover covers the board, the GPU and the RAM only; the RAM can also leave
#   sideways (`top`, world +x) through the top panel: the two routes of ram1 and ram2;
# - the CPU cooler is a tower: the heatsink on the CPU (closing it) and the fan on the
#   heatsink's side, so that the heatsink comes out upwards unhindered;
# - the top panel, front bezel, optical drive, cage, PSU cable and I/O shield leave
#   sideways (`out`/`in`); the I/O shield slides under where the board was; the chassis
#   leaves downwards (it stays on the table). Every other part leaves along item +z.
# The poses moved with the shapes (each part to the centre of its box; a few cm at most).
# Feature points (SPEC §7: the camera must see them past every other shape): each part's are
# a square on its item +z face, 0.6 of its width and depth; a screw's or clip's on its head,
# lifted to the top face of a part it fastens where the head lies inside that part. (The
# default 4 cm square round the item origin would reach into the neighbours of these small
# schematic parts, and they would hide each other.)
components:
  - {id: side_cover, features: [[-0.018, -0.027, 0.01], [0.018, -0.027, 0.01], [0.018, 0.027, 0.01], [-0.018, 0.027, 0.01]], name: Side cover, pose: {xyz: [0.505, 0.13, 0.09], rpy: [0, 0, -1.5708]},
     shape: {box: [0.06, 0.09, 0.02]}}
  - {id: top_panel, features: [[-0.012, -0.0018, 0.02], [0.012, -0.0018, 0.02], [0.012, 0.0018, 0.02], [-0.012, 0.0018, 0.02]], name: Top panel, pose: {xyz: [0.553, 0.115, 0.03], rpy: [0, 0, -1.5708]},
     shape: {box: [0.04, 0.006, 0.04]}, extract: {out: [0, 1, 0]}}
  - {id: front_bezel, features: [[-0.012, -0.003, 0.015], [0.012, -0.003, 0.015], [0.012, 0.003, 0.015], [-0.012, 0.003, 0.015]], name: Front bezel, pose: {xyz: [0.435, 0.05, 0.025], rpy: [0, 0, -1.5708]},
     shape: {box: [0.04, 0.01, 0.03]}, extract: {out: [0, -1, 0]}}
  - {id: chassis, name: Chassis, pose: {xyz: [0.5, 0.11, 0], rpy: [0, 0, -1.5708]},
     shape: {mesh: meshes/desktop_pc_chassis.stl, scale: 0.001}, extract: {down: [0, 0, -1]}}
  - {id: motherboard, features: [[-0.012, -0.024, 0.01], [0.012, -0.024, 0.01], [0.012, 0.024, 0.01], [-0.012, 0.024, 0.01]], name: Motherboard, pose: {xyz: [0.5, 0.12, 0.02], rpy: [0, 0, -1.5708]},
     shape: {box: [0.04, 0.08, 0.02]}}
  - {id: cpu, features: [[-0.006, -0.0045, 0.0075], [0.006, -0.0045, 0.0075], [0.006, 0.0045, 0.0075], [-0.006, 0.0045, 0.0075]], name: CPU, pose: {xyz: [0.5125, 0.09, 0.0225], rpy: [0, 0, -1.5708]},
     shape: {box: [0.02, 0.015, 0.015]}}
  - {id: heatsink, features: [[-0.0054, -0.0105, 0.015], [0.0054, -0.0105, 0.015], [0.0054, 0.0105, 0.015], [-0.0054, 0.0105, 0.015]], name: CPU heatsink, pose: {xyz: [0.5125, 0.089, 0.045], rpy: [0, 0, -1.5708]},
     shape: {box: [0.018, 0.035, 0.03]}}
  - {id: cpu_fan, features: [[-0.0054, -0.003, 0.0125], [0.0054, -0.003, 0.0125], [0.0054, 0.003, 0.0125], [-0.0054, 0.003, 0.0125]], name: CPU fan, pose: {xyz: [0.535, 0.089, 0.0475], rpy: [0, 0, -1.5708]},
     shape: {box: [0.018, 0.01, 0.025]}}
  - {id: cmos_battery, features: [[-0.003, -0.003, 0.005], [0.003, -0.003, 0.005], [0.003, 0.003, 0.005], [-0.003, 0.003, 0.005]], name: CMOS battery, pose: {xyz: [0.455, 0.125, 0.02], rpy: [0, 0, -1.5708]},
     shape: {box: [0.01, 0.01, 0.01]}}
  - {id: ram1, features: [[-0.003, -0.0015, 0.0075], [0.003, -0.0015, 0.0075], [0.003, 0.0015, 0.0075], [-0.003, 0.0015, 0.0075]], name: RAM module 1, pose: {xyz: [0.5425, 0.105, 0.0225], rpy: [0, 0, -1.5708]},
     shape: {box: [0.01, 0.005, 0.015]}, extract: {side: [0, 0, 1], top: [0, 1, 0]}}
  - {id: ram2, features: [[-0.003, -0.0015, 0.0075], [0.003, -0.0015, 0.0075], [0.003, 0.0015, 0.0075], [-0.003, 0.0015, 0.0075]], name: RAM module 2, pose: {xyz: [0.5425, 0.125, 0.0225], rpy: [0, 0, -1.5708]},
     shape: {box: [0.01, 0.005, 0.015]}, extract: {side: [0, 0, 1], top: [0, 1, 0]}}
  - {id: gpu, features: [[-0.006, -0.009, 0.01], [0.006, -0.009, 0.01], [0.006, 0.009, 0.01], [-0.006, 0.009, 0.01]], name: Graphics card, pose: {xyz: [0.515, 0.15, 0.02], rpy: [0, 0, -1.5708]},
     shape: {box: [0.02, 0.03, 0.02]}}
  - {id: wifi_card, features: [[-0.003, -0.003, 0.005], [0.003, -0.003, 0.005], [0.003, 0.003, 0.005], [-0.003, 0.003, 0.005]], name: Wi-Fi card, pose: {xyz: [0.455, 0.105, 0.02], rpy: [0, 0, -1.5708]},
     shape: {box: [0.01, 0.01, 0.01]}}
  - {id: psu, features: [[-0.0075, -0.0102, 0.015], [0.0075, -0.0102, 0.015], [0.0075, 0.0102, 0.015], [-0.0075, 0.0102, 0.015]], name: Power supply, pose: {xyz: [0.513, 0.1775, 0.025], rpy: [0, 0, -1.5708]},
     shape: {box: [0.025, 0.034, 0.03]}}
  - {id: psu_cable, features: [[-0.012, -0.003, 0.005], [0.012, -0.003, 0.005], [0.012, 0.003, 0.005], [-0.012, 0.003, 0.005]], name: PSU cable bundle, pose: {xyz: [0.491, 0.16, 0.025], rpy: [0, 0, -1.5708]},
     shape: {box: [0.04, 0.01, 0.01]}, extract: {out: [-1, 0, 0]}}
  - {id: sata_cable, features: [[-0.0135, -0.0018, 0.0025], [0.0135, -0.0018, 0.0025], [0.0135, 0.0018, 0.0025], [-0.0135, 0.0018, 0.0025]], name: SATA cable, pose: {xyz: [0.489, 0.0775, 0.0275], rpy: [0, 0, -1.5708]},
     shape: {box: [0.045, 0.006, 0.005]}}
  - {id: optical_drive, features: [[-0.012, -0.006, 0.01], [0.012, -0.006, 0.01], [0.012, 0.006, 0.01], [-0.012, 0.006, 0.01]], name: Optical drive, pose: {xyz: [0.455, 0.05, 0.02], rpy: [0, 0, -1.5708]},
     shape: {box: [0.04, 0.02, 0.02]}, extract: {out: [0, -1, 0]}}
  - {id: cage, features: [[-0.009, -0.012, 0.005], [0.009, -0.012, 0.005], [0.009, 0.012, 0.005], [-0.009, 0.012, 0.005]], name: Drive cage, pose: {xyz: [0.5, 0.045, 0.015], rpy: [0, 0, -1.5708]},
     shape: {box: [0.03, 0.04, 0.01]}, extract: {out: [1, 0, 0]}}
  - {id: hdd, features: [[-0.006, -0.009, 0.01], [0.006, -0.009, 0.01], [0.006, 0.009, 0.01], [-0.006, 0.009, 0.01]], name: Hard disk drive, pose: {xyz: [0.5, 0.045, 0.03], rpy: [0, 0, -1.5708]},
     shape: {box: [0.02, 0.03, 0.02]}}
  - {id: case_fan, features: [[-0.006, -0.006, 0.02], [0.006, -0.006, 0.02], [0.006, 0.006, 0.02], [-0.006, 0.006, 0.02]], name: Case fan, pose: {xyz: [0.43, 0.16, 0.03], rpy: [0, 0, -1.5708]},
     shape: {box: [0.02, 0.02, 0.04]}}
  - {id: io_shield, features: [[-0.003, -0.0036, 0.0075], [0.003, -0.0036, 0.0075], [0.003, 0.0036, 0.0075], [-0.003, 0.0036, 0.0075]], name: I/O shield, pose: {xyz: [0.478, 0.09, 0.0175], rpy: [0, 0, -1.5708]},
     shape: {box: [0.01, 0.012, 0.015]}, extract: {in: [-1, 0, 0]}}
fasteners:
  - {id: side_screw1, features: [[-0.001, -0.001, 0.015], [0.001, -0.001, 0.015], [0.001, 0.001, 0.015], [-0.001, 0.001, 0.015]], name: Side cover screw 1, fastens: [side_cover, chassis], costs: {screwdriver: 2.0},
     pose: {xyz: [0.5365, 0.15, 0.085], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.02}}}
  - {id: side_screw2, features: [[-0.001, -0.001, 0.015], [0.001, -0.001, 0.015], [0.001, 0.001, 0.015], [-0.001, 0.001, 0.015]], name: Side cover screw 2, fastens: [side_cover, chassis], costs: {screwdriver: 2.0},
     pose: {xyz: [0.465, 0.155, 0.085], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.02}}}
  - {id: top_screw1, features: [[-0.001, -0.001, 0.04], [0.001, -0.001, 0.04], [0.001, 0.001, 0.04], [-0.001, 0.001, 0.04]], name: Top panel screw 1, fastens: [top_panel, chassis], costs: {screwdriver: 2.0},
     pose: {xyz: [0.553, 0.1, 0.01], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.01}}}
  - {id: top_screw2, features: [[-0.001, -0.001, 0.04], [0.001, -0.001, 0.04], [0.001, 0.001, 0.04], [-0.001, 0.001, 0.04]], name: Top panel screw 2, fastens: [top_panel, chassis], costs: {screwdriver: 2.0},
     pose: {xyz: [0.553, 0.13, 0.01], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.01}}}
  - {id: mobo_screw1, features: [[-0.001, -0.001, 0.0125], [0.001, -0.001, 0.0125], [0.001, 0.001, 0.0125], [-0.001, 0.001, 0.0125]], name: Motherboard screw 1, fastens: [motherboard, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.465, 0.105, 0.0175], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.025}}}
  - {id: mobo_screw2, features: [[-0.001, -0.001, 0.0125], [0.001, -0.001, 0.0125], [0.001, 0.001, 0.0125], [-0.001, 0.001, 0.0125]], name: Motherboard screw 2, fastens: [motherboard, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.535, 0.105, 0.0175], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.025}}}
  - {id: mobo_screw3, features: [[-0.001, -0.001, 0.0125], [0.001, -0.001, 0.0125], [0.001, 0.001, 0.0125], [-0.001, 0.001, 0.0125]], name: Motherboard screw 3, fastens: [motherboard, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.465, 0.135, 0.0175], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.025}}}
  - {id: mobo_screw4, features: [[-0.001, -0.001, 0.0125], [0.001, -0.001, 0.0125], [0.001, 0.001, 0.0125], [-0.001, 0.001, 0.0125]], name: Motherboard screw 4, fastens: [motherboard, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.535, 0.135, 0.0175], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.025}}}
  - {id: heatsink_clip1, features: [[-0.001, -0.001, 0.002], [0.001, -0.001, 0.002], [0.001, 0.001, 0.002], [-0.001, 0.001, 0.002]], name: Heatsink clip 1, fastens: [heatsink, motherboard], costs: {pry_tool: 1.0, gripper: 1.8},
     pose: {xyz: [0.499, 0.099, 0.031], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.004}}}
  - {id: heatsink_clip2, features: [[-0.001, -0.001, 0.002], [0.001, -0.001, 0.002], [0.001, 0.001, 0.002], [-0.001, 0.001, 0.002]], name: Heatsink clip 2, fastens: [heatsink, motherboard], costs: {pry_tool: 1.0, gripper: 1.8},
     pose: {xyz: [0.526, 0.099, 0.031], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.004}}}
  - {id: fan_screw1, features: [[-0.001, -0.001, 0.01], [0.001, -0.001, 0.01], [0.001, 0.001, 0.01], [-0.001, 0.001, 0.01]], name: Fan screw 1, fastens: [cpu_fan, heatsink], costs: {screwdriver: 1.0},
     pose: {xyz: [0.53, 0.086, 0.05], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.01}}}
  - {id: fan_screw2, features: [[-0.001, -0.001, 0.02], [0.001, -0.001, 0.02], [0.001, 0.001, 0.02], [-0.001, 0.001, 0.02]], name: Fan screw 2, fastens: [cpu_fan, heatsink], costs: {screwdriver: 1.0},
     pose: {xyz: [0.53, 0.092, 0.04], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.01}}}
  - {id: gpu_screw, features: [[-0.001, -0.001, 0.0175], [0.001, -0.001, 0.0175], [0.001, 0.001, 0.0175], [-0.001, 0.001, 0.0175]], name: Graphics card screw, fastens: [gpu, chassis], costs: {screwdriver: 1.2},
     pose: {xyz: [0.52, 0.155, 0.0125], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.015}}}
  - {id: wifi_screw, features: [[-0.001, -0.001, 0.01], [0.001, -0.001, 0.01], [0.001, 0.001, 0.01], [-0.001, 0.001, 0.01]], name: Wi-Fi card screw, fastens: [wifi_card, motherboard], costs: {screwdriver: 1.0},
     pose: {xyz: [0.46, 0.105, 0.02], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.006}}}
  - {id: psu_screw1, features: [[-0.001, -0.001, 0.0275], [0.001, -0.001, 0.0275], [0.001, 0.001, 0.0275], [-0.001, 0.001, 0.0275]], name: PSU screw 1, fastens: [psu, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.52, 0.185, 0.0125], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.015}}}
  - {id: psu_screw2, features: [[-0.001, -0.001, 0.0275], [0.001, -0.001, 0.0275], [0.001, 0.001, 0.0275], [-0.001, 0.001, 0.0275]], name: PSU screw 2, fastens: [psu, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.505, 0.185, 0.0125], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.015}}}
  - {id: odd_screw, features: [[-0.001, -0.001, 0.0175], [0.001, -0.001, 0.0175], [0.001, 0.001, 0.0175], [-0.001, 0.001, 0.0175]], name: Optical drive screw, fastens: [optical_drive, chassis], costs: {screwdriver: 1.2},
     pose: {xyz: [0.455, 0.05, 0.0125], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.015}}}
  - {id: cage_screw1, features: [[-0.001, -0.001, 0.0075], [0.001, -0.001, 0.0075], [0.001, 0.001, 0.0075], [-0.001, 0.001, 0.0075]], name: Drive cage screw 1, fastens: [cage, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.481, 0.045, 0.0125], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.015}}}
  - {id: cage_screw2, features: [[-0.001, -0.001, 0.0075], [0.001, -0.001, 0.0075], [0.001, 0.001, 0.0075], [-0.001, 0.001, 0.0075]], name: Drive cage screw 2, fastens: [cage, chassis], costs: {screwdriver: 1.5},
     pose: {xyz: [0.519, 0.045, 0.0125], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.015}}}
  - {id: hdd_screw1, features: [[-0.001, -0.001, 0.0175], [0.001, -0.001, 0.0175], [0.001, 0.001, 0.0175], [-0.001, 0.001, 0.0175]], name: HDD screw 1, fastens: [hdd, cage], costs: {screwdriver: 1.2},
     pose: {xyz: [0.49, 0.04, 0.0225], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.015}}}
  - {id: hdd_screw2, features: [[-0.001, -0.001, 0.0175], [0.001, -0.001, 0.0175], [0.001, 0.001, 0.0175], [-0.001, 0.001, 0.0175]], name: HDD screw 2, fastens: [hdd, cage], costs: {screwdriver: 1.2},
     pose: {xyz: [0.51, 0.04, 0.0225], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.015}}}
  - {id: fan_case_screw, features: [[-0.001, -0.001, 0.0375], [0.001, -0.001, 0.0375], [0.001, 0.001, 0.0375], [-0.001, 0.001, 0.0375]], name: Case fan screw, fastens: [case_fan, chassis], costs: {screwdriver: 1.0},
     pose: {xyz: [0.43, 0.16, 0.0125], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.015}}}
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
# SPEC §7 is on (servo.geometry, default true): with the feature points on the parts' top
# faces and the screws' heads (see above) the camera's lines of sight say what must come off
# first: the side cover hides the RAM, so the RAM comes out after it, not through the top
# panel (which the servo cost alone prefers; `geometry: false` gives that plan back).
servo: {enabled: true, gain: 1.0, dt: 0.04, max_iterations: 1000, tolerance: 0.5,
        interaction: current, k_r: 0.5, k_v: 0.5, weight: 0.05}
planner: {initial_tool: null}
