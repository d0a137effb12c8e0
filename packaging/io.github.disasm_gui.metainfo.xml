<?xml version="1.0" encoding="UTF-8"?>
<!-- AppStream metadata of the desktop app (https://www.freedesktop.org/software/appstream/docs/).
     Installed by install-launcher.sh into ~/.local/share/metainfo/. Keep <release> in step
     with the version in disasm_gui/__init__.py: packaging/build.sh checks it. -->
<component type="desktop-application">
  <id>io.github.disasm_gui</id>
  <metadata_license>CC0-1.0</metadata_license>
  <project_license>MIT</project_license>
  <name>disasm-gui</name>
  <summary>Plan robotic disassembly with visual-servoing costs</summary>
  <developer id="io.github.disasm_gui">
    <name>The disasm-gui developers</name>
  </developer>
  <description>
    <p>
      disasm-gui plans robotic disassembly. A product is modelled as a hierarchy of components,
      fasteners and subassemblies, with the tools that can undo each union and what that costs.
      The app finds the cheapest sequence of steps for a robot with an eye-in-hand camera to
      take one component out: which steps, in which order, with which tools.
    </p>
    <p>
      The cost of moving a part includes the quality of the visually servoed robot trajectory
      that moves it, scored by the arm's manipulability and the camera's perceptibility, as in
      the paper "Disassembly Planning using Visual Servoing".
    </p>
    <ul>
      <li>Edit products in a tree with undo, see the paper's matrices update as you go</li>
      <li>Exact optimal plans with tool changes and alternatives, or the paper's planner</li>
      <li>Visual-servoing trajectories of a UR5 (or another URDF arm) computed with Pinocchio</li>
      <li>The same planning from the command line with the disasm program, as JSON</li>
    </ul>
  </description>
  <launchable type="desktop-id">disasm-gui.desktop</launchable>
  <provides>
    <binary>disasm-gui</binary>
    <binary>disasm</binary>
  </provides>
  <categories>
    <category>Science</category>
    <category>Engineering</category>
  </categories>
  <keywords>
    <keyword>disassembly</keyword>
    <keyword>robot</keyword>
    <keyword>planning</keyword>
    <keyword>visual servoing</keyword>
  </keywords>
  <content_rating type="oars-1.1"/>
  <releases>
    <release version="0.1.0" date="2026-12-12">
      <description>
        <p>First release: product editor, optimal and paper planners, visual-servoing costs,
        desktop bundle.</p>
      </description>
    </release>
  </releases>
</component>
