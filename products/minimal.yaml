# The smallest complete product: a cover screwed to a chassis, closing a board.
format: disasm-product/1
name: Minimal box
tools:
  - {id: screwdriver, name: Electric screwdriver, change_cost: 3.0, standoff: 0.25}
  - {id: gripper, name: Parallel gripper, change_cost: 2.0}
components:
  - id: cover
    name: Cover
    pose: {xyz: [0.49, 0.11, 0.12], rpy: [0, 0, -1.5708]}
  - id: board
    name: Board
    pose: {xyz: [0.48, 0.10, 0.08], rpy: [0, 0, -1.5708]}
  - id: chassis
    name: Chassis
    pose: {xyz: [0.50, 0.12, 0.03], rpy: [0, 0, -1.5708]}
fasteners:
  - {id: s1, name: Cover screw, fastens: [cover, chassis], costs: {screwdriver: 2.0},
     pose: {xyz: [0.52, 0.14, 0.12], rpy: [0, 0, -1.5708]}}
unions:
  - {between: [cover, chassis], kind: contact, costs: {gripper: 1.0}}
  - {between: [cover, board], kind: closure, costs: {gripper: 0.5}}
  - {between: [board, chassis], kind: contact, costs: {gripper: 1.5, screwdriver: 4.0}}
servo: {weight: 0.05}   # servo(X, t) = weight / C_r: comparable with the base costs
