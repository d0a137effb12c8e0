# The smallest complete product: a cover screwed to a chassis, closing a board.
format: disasm-product/1
name: Minimal box
tools:
  - {id: screwdriver, name: Electric screwdriver, change_cost: 3.0, standoff: 0.25}
  - {id: gripper, name: Parallel gripper, change_cost: 2.0}
components:
  - id: cover
    name: Cover
    pose: {xyz: [0.45, -0.10, 0.20], rpy: [0, 0, 0]}
  - id: board
    name: Board
    pose: {xyz: [0.45, -0.10, 0.15], rpy: [0, 0, 0]}
  - id: chassis
    name: Chassis
fasteners:
  - {id: s1, name: Cover screw, fastens: [cover, chassis], costs: {screwdriver: 2.0},
     pose: {xyz: [0.50, -0.05, 0.20], rpy: [0, 0, 0]}}
unions:
  - {between: [cover, chassis], kind: contact, costs: {gripper: 1.0}}
  - {between: [cover, board], kind: closure, costs: {gripper: 0.5}}
  - {between: [board, chassis], kind: contact, costs: {gripper: 1.5, screwdriver: 4.0}}
