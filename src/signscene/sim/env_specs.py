"""The table of the nine environment types: looks, layout mixes, structures, vocabularies.

Read through :func:`signscene.sim.envs.env_spec`.
"""

from __future__ import annotations

from signscene.instructions import StructureClass
from signscene.sim.envs import (
    EnvSpec,
    EnvType,
    Look,
    Mount,
    Pattern,
    PropKind,
    Rgb,
    SignStyle,
    StructureOption,
    SurfaceLook,
    SymbolLayout,
    Topology,
)
from signscene.sim.vocabulary import VOCABULARIES

__all__ = ["ENV_SPECS"]


def _surf(pattern: Pattern, base: Rgb, accent: Rgb, period_m: float = 0.6) -> SurfaceLook:
    return SurfaceLook(pattern=pattern, base_rgb=base, accent_rgb=accent, period_m=period_m)


_S = StructureClass
_SKY_TOP: Rgb = (96, 150, 214)
_SKY_HORIZON: Rgb = (206, 222, 236)
_INDOOR_PROPS = (PropKind.PILLAR, PropKind.BENCH, PropKind.PLANTER, PropKind.BIN, PropKind.POSTER)
_OUTDOOR_PROPS = (PropKind.TREE, PropKind.LAMP, PropKind.BENCH, PropKind.BIN, PropKind.BUILDING)


def _indoor_look(floor: SurfaceLook, wall: SurfaceLook, ceiling: SurfaceLook, sign: SignStyle) -> Look:
    void = (128, 126, 122)
    return Look(floor=floor, ground=None, wall=wall, ceiling=ceiling, sky_top_rgb=void,
                sky_horizon_rgb=void, sign=sign)


def _outdoor_look(floor: SurfaceLook, sign: SignStyle) -> Look:
    grass = _surf(Pattern.GRASS, (88, 128, 58), (128, 160, 70), 1.0)
    return Look(floor=floor, ground=grass, wall=None, ceiling=None, sky_top_rgb=_SKY_TOP,
                sky_horizon_rgb=_SKY_HORIZON, sign=sign)


def _specs() -> dict[EnvType, EnvSpec]:
    t, y, x, bend, plaza = Topology.T, Topology.Y, Topology.X, Topology.BEND, Topology.PLAZA
    wall_m, hang, totem = Mount.WALL, Mount.HANGING, Mount.TOTEM
    esc_up = StructureOption(structure=_S.ESCALATOR, level_change=1, weight=1.0)
    esc_down = StructureOption(structure=_S.ESCALATOR, level_change=-1, weight=1.0)
    stairs_up = StructureOption(structure=_S.STAIRS, level_change=1, weight=1.0)
    stairs_down = StructureOption(structure=_S.STAIRS, level_change=-1, weight=0.7)
    lift = StructureOption(structure=_S.LIFT, level_change=0, weight=1.0)
    travelator = StructureOption(structure=_S.TRAVELATOR, level_change=0, weight=1.2)
    white: Rgb = (250, 250, 250)
    ceiling = _surf(Pattern.CEILING_TILES, (232, 232, 228), (200, 200, 196), 0.6)
    specs = [
        EnvSpec(
            env=EnvType.CAMPUS, outdoor=True,
            look=_outdoor_look(
                _surf(Pattern.PAVERS, (168, 120, 100), (120, 96, 86), 0.4),
                SignStyle(board_rgb=(0, 45, 98), text_rgb=white, border_rgb=(239, 124, 0),
                          header_rgb=(239, 124, 0), symbol_layout=SymbolLayout.LEFT,
                          row_height_m=0.16,
                          family="campus_green")),
            wall_height_m=(3.0, 3.0), path_width_m=(2.2, 3.4),
            topologies=((t, 0.3), (y, 0.3), (x, 0.2), (bend, 0.2)),
            structures=(stairs_up, stairs_down), max_structures=1, structure_probability=0.4,
            mounts=((totem, 1.0),), props=_OUTDOOR_PROPS, vocabulary=VOCABULARIES["campus"]),
        EnvSpec(
            env=EnvType.OUTDOORS, outdoor=True,
            look=_outdoor_look(
                _surf(Pattern.ASPHALT, (92, 92, 96), (140, 140, 140), 1.0),
                SignStyle(board_rgb=(36, 84, 52), text_rgb=(250, 246, 230),
                          border_rgb=(250, 246, 230), header_rgb=(96, 64, 40),
                          symbol_layout=SymbolLayout.RIGHT, row_height_m=0.16,
                          family="outdoor_brown")),
            wall_height_m=(3.0, 3.0), path_width_m=(2.0, 4.0),
            topologies=((y, 0.35), (t, 0.25), (x, 0.2), (plaza, 0.2)),
            structures=(stairs_up, stairs_down), max_structures=1, structure_probability=0.35,
            mounts=((totem, 1.0),), props=_OUTDOOR_PROPS, vocabulary=VOCABULARIES["outdoors"]),
        EnvSpec(
            env=EnvType.HOSPITAL_A, outdoor=False,
            look=_indoor_look(
                _surf(Pattern.TILES, (206, 204, 196), (170, 168, 160), 0.6),
                _surf(Pattern.PLASTER, (236, 234, 226), (150, 160, 170), 1.2), ceiling,
                SignStyle(board_rgb=(0, 84, 150), text_rgb=white, border_rgb=(200, 220, 240),
                          header_rgb=(0, 56, 104), row_height_m=0.17,
                          family="hospital_blue")),
            wall_height_m=(2.9, 3.3), path_width_m=(2.4, 3.2),
            topologies=((t, 0.35), (x, 0.25), (bend, 0.25), (y, 0.15)),
            structures=(lift, stairs_up, stairs_down), max_structures=2,
            structure_probability=0.8,
            mounts=((wall_m, 0.5), (hang, 0.35), (totem, 0.15)), props=_INDOOR_PROPS,
            vocabulary=VOCABULARIES["hospital"]),
        EnvSpec(
            env=EnvType.HOSPITAL_B, outdoor=False,
            look=_indoor_look(
                _surf(Pattern.MARBLE, (214, 200, 178), (176, 160, 140), 0.8),
                _surf(Pattern.PANELS, (206, 222, 214), (160, 176, 168), 1.2), ceiling,
                SignStyle(board_rgb=(22, 60, 130), text_rgb=white, border_rgb=(22, 60, 130),
                          header_rgb=(0, 128, 120), symbol_layout=SymbolLayout.BY_DIRECTION,
                          row_height_m=0.17, row_separators=True,
                          family="clinic_teal")),
            wall_height_m=(3.2, 3.8), path_width_m=(3.0, 4.5),
            topologies=((t, 0.3), (x, 0.25), (bend, 0.2), (y, 0.1), (plaza, 0.15)),
            structures=(esc_up, esc_down, lift, stairs_up), max_structures=2,
            structure_probability=0.85,
            mounts=((wall_m, 0.4), (hang, 0.45), (totem, 0.15)), props=_INDOOR_PROPS,
            vocabulary=VOCABULARIES["hospital"]),
        EnvSpec(
            env=EnvType.MALL_A, outdoor=False,
            look=_indoor_look(
                _surf(Pattern.MARBLE, (226, 218, 204), (190, 180, 164), 1.2),
                _surf(Pattern.PANELS, (214, 208, 198), (120, 110, 100), 2.4), ceiling,
                SignStyle(board_rgb=(44, 44, 50), text_rgb=white, border_rgb=(180, 150, 90),
                          header_rgb=(180, 150, 90), symbol_layout=SymbolLayout.LEFT,
                          row_height_m=0.18,
                          family="mall_gold")),
            wall_height_m=(4.0, 5.0), path_width_m=(4.0, 6.0),
            topologies=((plaza, 0.6), (t, 0.2), (y, 0.2)),
            structures=(esc_up, esc_down, lift, travelator), max_structures=2,
            structure_probability=0.9,
            mounts=((hang, 0.5), (totem, 0.3), (wall_m, 0.2)), props=_INDOOR_PROPS,
            vocabulary=VOCABULARIES["mall"]),
        EnvSpec(
            env=EnvType.MALL_B, outdoor=False,
            look=_indoor_look(
                _surf(Pattern.TILES, (180, 180, 184), (140, 140, 146), 0.8),
                _surf(Pattern.PLASTER, (240, 240, 238), (200, 200, 200), 1.2), ceiling,
                SignStyle(board_rgb=(238, 238, 236), text_rgb=(30, 30, 34),
                          border_rgb=(200, 30, 40), header_rgb=(200, 30, 40),
                          symbol_layout=SymbolLayout.RIGHT, row_height_m=0.18,
                          row_separators=True,
                          family="mall_white")),
            wall_height_m=(4.0, 4.8), path_width_m=(4.0, 6.0),
            topologies=((plaza, 0.6), (t, 0.2), (y, 0.2)),
            structures=(esc_up, esc_down, lift, stairs_up), max_structures=2,
            structure_probability=0.9,
            mounts=((hang, 0.5), (totem, 0.3), (wall_m, 0.2)), props=_INDOOR_PROPS,
            vocabulary=VOCABULARIES["mall"]),
        EnvSpec(
            env=EnvType.MALL_C, outdoor=False,
            look=_indoor_look(
                _surf(Pattern.CONCRETE, (170, 166, 160), (130, 126, 120), 2.0),
                _surf(Pattern.PANELS, (90, 74, 60), (60, 50, 40), 1.8),
                _surf(Pattern.METAL, (60, 60, 64), (40, 40, 44), 1.0),
                SignStyle(board_rgb=(20, 20, 22), text_rgb=(236, 200, 120),
                          border_rgb=(236, 200, 120), header_rgb=(90, 70, 40),
                          symbol_layout=SymbolLayout.BY_DIRECTION, row_height_m=0.18,
                          family="station_mono")),
            wall_height_m=(4.5, 5.5), path_width_m=(4.5, 6.5),
            topologies=((plaza, 0.5), (t, 0.25), (y, 0.25)),
            structures=(esc_up, esc_down, travelator, lift), max_structures=2,
            structure_probability=0.9,
            mounts=((hang, 0.55), (totem, 0.3), (wall_m, 0.15)), props=_INDOOR_PROPS,
            vocabulary=VOCABULARIES["mall"]),
        EnvSpec(
            env=EnvType.MRT, outdoor=False,
            look=_indoor_look(
                _surf(Pattern.TILES, (150, 150, 150), (110, 110, 112), 0.5),
                _surf(Pattern.PANELS, (196, 200, 204), (130, 136, 140), 1.0),
                _surf(Pattern.METAL, (190, 192, 196), (150, 152, 156), 0.3),
                SignStyle(board_rgb=(52, 56, 60), text_rgb=white, border_rgb=(252, 200, 0),
                          header_rgb=(252, 200, 0), symbol_layout=SymbolLayout.LEFT,
                          row_height_m=0.18, row_separators=True,
                          family="mrt_grey")),
            wall_height_m=(3.2, 4.0), path_width_m=(3.0, 5.0),
            topologies=((t, 0.35), (x, 0.25), (bend, 0.2), (plaza, 0.2)),
            structures=(esc_up, esc_down, stairs_up, stairs_down, lift), max_structures=2,
            structure_probability=0.9,
            mounts=((hang, 0.55), (wall_m, 0.35), (totem, 0.1)), props=_INDOOR_PROPS,
            vocabulary=VOCABULARIES["mrt"]),
        EnvSpec(
            env=EnvType.AIRPORT, outdoor=False,
            look=_indoor_look(
                _surf(Pattern.CARPET, (120, 96, 110), (70, 60, 90), 0.9),
                _surf(Pattern.PANELS, (222, 222, 218), (170, 170, 166), 1.6),
                _surf(Pattern.METAL, (236, 236, 232), (200, 200, 196), 0.4),
                SignStyle(board_rgb=(30, 30, 36), text_rgb=(255, 206, 0),
                          border_rgb=(30, 30, 36), header_rgb=(70, 70, 80),
                          symbol_layout=SymbolLayout.BY_DIRECTION, row_height_m=0.2,
                          row_separators=True,
                          family="airport_yellow")),
            wall_height_m=(4.5, 6.0), path_width_m=(5.0, 8.0),
            topologies=((plaza, 0.6), (y, 0.2), (t, 0.2)),
            structures=(travelator, esc_up, esc_down, lift), max_structures=2,
            structure_probability=0.9,
            mounts=((hang, 0.6), (totem, 0.25), (wall_m, 0.15)), props=_INDOOR_PROPS,
            vocabulary=VOCABULARIES["airport"]),
    ]
    return {spec.env: spec for spec in specs}



ENV_SPECS: dict[EnvType, EnvSpec] = _specs()
"""Recipe of every environment type."""
