# The 15-part external gear pump of the robotic-disassembly literature: four cover screws,
# the cover and its O-ring, the drive and driven gears on their shafts, the shaft seal,
# two bushings, a key and the body. The pump stands upright, cover up, on the work table.
format: disasm-product/1
name: Gear pump
tools:
  - {id: screwdriver, name: Hex screwdriver, change_cost: 3.0, standoff: 0.25}
  - {id: gripper, name: Parallel gripper, change_cost: 2.0, standoff: 0.3}
  - {id: suction, name: Suction cup, change_cost: 1.0, standoff: 0.28}
# Geometry (SPEC §6): `disasm infer products/gear_pump.yaml` gives exactly the unions below.
# The housing (meshes/gear_pump_body.stl, made by assemblies/make_gear_pump.py) is a floor
# and four corner posts that carry the cover: five convex bodies, so the gears, the shafts
# and the small parts sit in an open cage. The gears stand on their shafts and leave upwards
# (item +z), under the cover only; the shafts slide out sideways under them (drive to -y,
# driven to +y, `out`), the key to +x, the seal to -x; each bushing slides to +x, through
# its shaft, which is what closes it; the body leaves downwards (it stays on the table).
# To fit these shapes the shafts, key, seal, bushings and O-ring were moved from their
# earlier schematic poses (by 1.5 to 5 cm), the cover and gears kept theirs.
# Feature points (SPEC §7: the camera must see them past every other shape): each part's are
# a square on its item +z face, 0.6 of its width and depth (a cylinder's 0.5 of its radius
# each way); the screws' below.
components:
  - {id: cover, features: [[-0.027, -0.027, 0.01], [0.027, -0.027, 0.01], [0.027, 0.027, 0.01], [-0.027, 0.027, 0.01]], name: Pump cover, pose: {xyz: [0.49, 0.11, 0.14], rpy: [0, 0, -1.5708]},
     shape: {box: [0.09, 0.09, 0.02]}}
  - {id: o_ring, features: [[-0.0035, -0.0035, 0.0025], [0.0035, -0.0035, 0.0025], [0.0035, 0.0035, 0.0025], [-0.0035, 0.0035, 0.0025]], name: Cover O-ring, pose: {xyz: [0.455, 0.115, 0.0825], rpy: [0, 0, -1.5708]},
     shape: {cylinder: {radius: 0.007, length: 0.005}}}
  - {id: drive_gear, features: [[-0.01, -0.01, 0.005], [0.01, -0.01, 0.005], [0.01, 0.01, 0.005], [-0.01, 0.01, 0.005]], name: Drive gear, pose: {xyz: [0.49, 0.09, 0.11], rpy: [0, 0, -1.5708]},
     shape: {cylinder: {radius: 0.02, length: 0.01}}}
  - {id: driven_gear, features: [[-0.01, -0.01, 0.005], [0.01, -0.01, 0.005], [0.01, 0.01, 0.005], [-0.01, 0.01, 0.005]], name: Driven gear, pose: {xyz: [0.49, 0.13, 0.11], rpy: [0, 0, -1.5708]},
     shape: {cylinder: {radius: 0.02, length: 0.01}}}
  - {id: drive_shaft, features: [[-0.003, -0.003, 0.0125], [0.003, -0.003, 0.0125], [0.003, 0.003, 0.0125], [-0.003, 0.003, 0.0125]], name: Drive shaft, pose: {xyz: [0.49, 0.09, 0.0925], rpy: [0, 0, -1.5708]},
     shape: {cylinder: {radius: 0.006, length: 0.025}}, extract: {out: [1, 0, 0]}}
  - {id: driven_shaft, features: [[-0.003, -0.003, 0.0125], [0.003, -0.003, 0.0125], [0.003, 0.003, 0.0125], [-0.003, 0.003, 0.0125]], name: Driven shaft, pose: {xyz: [0.49, 0.13, 0.0925], rpy: [0, 0, -1.5708]},
     shape: {cylinder: {radius: 0.006, length: 0.025}}, extract: {out: [-1, 0, 0]}}
  - {id: key, features: [[-0.0012, -0.0018, 0.0065], [0.0012, -0.0018, 0.0065], [0.0012, 0.0018, 0.0065], [-0.0012, 0.0018, 0.0065]], name: Shaft key, pose: {xyz: [0.499, 0.09, 0.0985], rpy: [0, 0, -1.5708]},
     shape: {box: [0.004, 0.006, 0.013]}, extract: {out: [0, 1, 0]}}
  - {id: shaft_seal, features: [[-0.0015, -0.0018, 0.005], [0.0015, -0.0018, 0.005], [0.0015, 0.0018, 0.005], [-0.0015, 0.0018, 0.005]], name: Shaft seal, pose: {xyz: [0.49, 0.0985, 0.085], rpy: [0, 0, -1.5708]},
     shape: {box: [0.005, 0.006, 0.01]}, extract: {out: [0, -1, 0]}}
  - {id: bushing1, features: [[-0.0018, -0.0024, 0.005], [0.0018, -0.0024, 0.005], [0.0018, 0.0024, 0.005], [-0.0018, 0.0024, 0.005]], name: Drive bushing, pose: {xyz: [0.474, 0.09, 0.085], rpy: [0, 0, -1.5708]},
     shape: {box: [0.006, 0.008, 0.01]}, extract: {out: [0, 1, 0]}}
  - {id: bushing2, features: [[-0.0018, -0.0024, 0.005], [0.0018, -0.0024, 0.005], [0.0018, 0.0024, 0.005], [-0.0018, 0.0024, 0.005]], name: Driven bushing, pose: {xyz: [0.474, 0.13, 0.085], rpy: [0, 0, -1.5708]},
     shape: {box: [0.006, 0.008, 0.01]}, extract: {out: [0, 1, 0]}}
  - {id: body, name: Pump body, pose: {xyz: [0.49, 0.11, 0.08], rpy: [0, 0, -1.5708]},
     shape: {mesh: meshes/gear_pump_body.stl, scale: 0.001}, extract: {down: [0, 0, -1]}}
# Each screw's feature points float 1 mm above its head (its shape is buried in the cover
# and the body), where the camera sees them past the cover (SPEC §7).
fasteners:
  - {id: screw1, name: Cover screw 1, fastens: [cover, body], costs: {screwdriver: 1.0},
     pose: {xyz: [0.46, 0.08, 0.14], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.03}},
     features: [[-0.01, -0.01, 0.016], [0.01, -0.01, 0.016], [0.01, 0.01, 0.016], [-0.01, 0.01, 0.016]]}
  - {id: screw2, name: Cover screw 2, fastens: [cover, body], costs: {screwdriver: 1.0},
     pose: {xyz: [0.52, 0.08, 0.14], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.03}},
     features: [[-0.01, -0.01, 0.016], [0.01, -0.01, 0.016], [0.01, 0.01, 0.016], [-0.01, 0.01, 0.016]]}
  - {id: screw3, name: Cover screw 3, fastens: [cover, body], costs: {screwdriver: 1.0},
     pose: {xyz: [0.46, 0.14, 0.14], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.03}},
     features: [[-0.01, -0.01, 0.016], [0.01, -0.01, 0.016], [0.01, 0.01, 0.016], [-0.01, 0.01, 0.016]]}
  - {id: screw4, name: Cover screw 4, fastens: [cover, body], costs: {screwdriver: 1.0},
     pose: {xyz: [0.52, 0.14, 0.14], rpy: [0, 0, -1.5708]}, shape: {cylinder: {radius: 0.002, length: 0.03}},
     features: [[-0.01, -0.01, 0.016], [0.01, -0.01, 0.016], [0.01, 0.01, 0.016], [-0.01, 0.01, 0.016]]}
subassemblies:
  - {id: drive_asm, name: Drive shaft assembly, members: [drive_shaft, drive_gear, key],
     pose: {xyz: [0.49, 0.09, 0.115], rpy: [0, 0, -1.5708]}}
unions:
  - {between: [cover, body], kind: contact, costs: {gripper: 1.0, suction: 0.8}}
  - {between: [cover, o_ring], kind: closure, costs: {gripper: 0.2, suction: 0.2}}
  - {between: [cover, drive_gear], kind: closure, costs: {gripper: 0.2}}
  - {between: [cover, driven_gear], kind: closure, costs: {gripper: 0.2}}
  - {between: [o_ring, body], kind: contact, costs: {gripper: 0.6}}
  - {between: [drive_gear, driven_gear], kind: contact, costs: {gripper: 0.5}}
  - {between: [drive_gear, drive_shaft], kind: contact, costs: {gripper: 0.8}}
  - {between: [key, drive_gear], kind: contact, costs: {gripper: 0.3}}
  - {between: [key, drive_shaft], kind: contact, costs: {gripper: 0.3}}
  - {between: [driven_gear, driven_shaft], kind: contact, costs: {gripper: 0.7}}
  - {between: [driven_shaft, body], kind: contact, costs: {gripper: 0.9}}
  - {between: [drive_shaft, body], kind: contact, costs: {gripper: 1.2}}
  - {between: [shaft_seal, drive_shaft], kind: contact, costs: {gripper: 0.4}}
  - {between: [shaft_seal, body], kind: contact, costs: {gripper: 0.8, suction: 0.9}}
  - {between: [drive_shaft, bushing1], kind: closure, costs: {gripper: 0.2}}
  - {between: [driven_shaft, bushing2], kind: closure, costs: {gripper: 0.2}}
  - {between: [bushing1, body], kind: contact, costs: {gripper: 0.6, suction: 0.5}}
  - {between: [bushing2, body], kind: contact, costs: {gripper: 0.6, suction: 0.5}}
servo: {weight: 0.05}   # servo(X, t) = weight / C_r: comparable with the base costs
