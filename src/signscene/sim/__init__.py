"""SignScene-Sim: procedural sign scenes, their ground truth, and a fast renderer.

Modules, bottom to top:

* :mod:`~signscene.sim.envs`, :mod:`~signscene.sim.env_specs`, :mod:`~signscene.sim.vocabulary`:
  the nine environment types (look, sign style, layout mix, structures, destination names).
* :mod:`~signscene.sim.objects`, :mod:`~signscene.sim.world`: ground-truth dataclasses
  (world, branches, structures, signs and their rows, walls, props) with a JSON round trip.
* :mod:`~signscene.sim.layout`, :mod:`~signscene.sim.structures`, :mod:`~signscene.sim.signage`,
  :mod:`~signscene.sim.props`, :mod:`~signscene.sim.generate`: building a world from a seed
  (:func:`signscene.sim.generate.generate_world`).
* :mod:`~signscene.sim.signs`, :mod:`~signscene.sim.textures`: sign faces and surface textures.
* :mod:`~signscene.sim.artwork`, :mod:`~signscene.sim.pictograms`: held-out symbol artwork
  (arrow styles, pictogram families), drawn independently of :mod:`signscene.assets.symbols`.
* :mod:`~signscene.sim.board_families`, :mod:`~signscene.sim.place_names`,
  :mod:`~signscene.sim.boards`: board design families and a standalone board painter
  (:func:`~signscene.sim.boards.paint_board`, :func:`~signscene.sim.boards.random_board`).
* :mod:`~signscene.sim.meshbuilder`, :mod:`~signscene.sim.structure_meshes`,
  :mod:`~signscene.sim.meshes`, :mod:`~signscene.sim.instances`: the world as one triangle
  mesh with per-face instance ids (scheme in :mod:`~signscene.sim.instances`).
* :mod:`~signscene.sim.render`: :class:`~signscene.sim.render.Renderer` (RGB, depth, ids).
* :mod:`~signscene.sim.trajectory`: a hand-held recording path around the first sign.
* :mod:`~signscene.sim.difficulty`: the ``easy`` / ``realistic`` / ``hard`` presets;
  :mod:`~signscene.sim.distractors` (ads, screens, pillars in front of signs),
  :mod:`~signscene.sim.people` (people crossing the view) and
  :mod:`~signscene.sim.camera_effects` (motion blur, exposure, glare, grain) are what they add;
  :mod:`~signscene.sim.stats` measures a written dataset's difficulty.

Conventions are the project's (README, "Conventions"): world z up, metres; cameras OpenCV
(x right, y down, z forward); transforms ``a_from_b``; the sign frame has +x from the reader
into the face, +z up, +y the reader's left; randomness only from explicit seeds/generators.
"""
