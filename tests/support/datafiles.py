"""Named paths of the shipped test dumps (MDAnalysis ``datafiles.py`` style).

All files are real LIGGGHTS 3.8.0 output made by the inputs in ``tests/data/inputs/``
(regenerate with ``bash tests/data/inputs/make_testdata.sh``; see ``tests/data/README.md``).
"""

from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent.parent / "data"

#: (1) 244 spheres (r = 0.9 / 1.1 mm), box 12 x 12 x 24 mm, boundary ``pp pp fm``, bottom
#: plane sheared along x; 9 frames (timesteps 20000..28000 every 1000), unsorted ids, columns
#: ``id type x y z ix iy iz vx vy vz omegax omegay omegaz radius c_cn f_avg[1] f_avg[2]``.
SPHERES = str(DATA_DIR / "dump.spheres")
#: (3) the same file, gzip'd.
SPHERES_GZ = str(DATA_DIR / "dump.spheres.gz")
#: (4) the same run, one file per frame (timesteps 20000..28000 every 2000), scaled positions
#: and another column order: ``radius xs ys zs id type vx``, no image flags.
SPHERES_PATTERN = str(DATA_DIR / "spheres_frames" / "dump.spheres_*.txt")
SPHERES_FRAMES = sorted(str(p) for p in (DATA_DIR / "spheres_frames").glob("dump.spheres_*.txt"))
#: (5) dump.spheres cut in the middle of a line of its 4th frame (3 complete frames).
SPHERES_TRUNCATED = str(DATA_DIR / "dump.spheres_truncated")
#: (6) ``dump custom/vtk`` of the same run: legacy VTK (POLYDATA, version 5.1) and XML .vtu,
#: timesteps 20000 and 24000, with the ``spheres_boundingBox_*`` box files; one .vtp.
SPHERES_VTK_PATTERN = str(DATA_DIR / "spheres_vtk" / "spheres_*[0-9].vtk")
SPHERES_VTU_PATTERN = str(DATA_DIR / "spheres_vtk" / "spheres_*[0-9].vtu")
SPHERES_VTK = str(DATA_DIR / "spheres_vtk" / "spheres_20000.vtk")
SPHERES_VTU = str(DATA_DIR / "spheres_vtk" / "spheres_20000.vtu")
#: XML PolyData (.vtp) of timestep 24000 (its box: spheres_boundingBox_24000.vtr)
SPHERES_VTP = str(DATA_DIR / "spheres_vtk" / "spheres_24000.vtp")
#: timesteps present in each of the above
SPHERES_TIMESTEPS = tuple(range(20000, 28001, 1000))
SPHERES_FRAME_TIMESTEPS = tuple(range(20000, 28001, 2000))
SPHERES_VTK_TIMESTEPS = (20000, 24000)
SPHERES_N = 244

#: (2) 40 multisphere rods (4 spheres of r = 1 mm, 1 mm apart) = 160 spheres, box 16 x 16 x 30 mm,
#: 5 frames (20000..28000 every 2000); columns ``id type mol id_multisphere x y z ix iy iz
#: xu yu zu vx vy vz radius``.
RODS = str(DATA_DIR / "dump.rods")
#: ``dump local`` of ``compute multisphere`` properties, one row per body: c_msid (body id),
#: c_msx[1..3] (xcm), c_msm (mass), c_msi[1..3] (principal moments), c_msex/ey/ez[1..3]
#: (principal axes in the space frame).
RODS_LOCAL = str(DATA_DIR / "dump.rods_local")
RODS_N_BODIES = 40
RODS_N_SPHERES = 160

#: (7) spheres poured by ``fix insert/rate/region``: 7 frames (0..3000 every 500) with
#: 0, 30, 60, 79, 98, 112, 120 particles.
INSERT = str(DATA_DIR / "dump.insert")
INSERT_COUNTS = (0, 30, 60, 79, 98, 112, 120)

#: (8) a ``dem_cases`` run directory of ``tiny_spheres_straight`` (481 spheres on a rough base,
#: straight cell 6 d × 14 d, H = 5 d, sheared 2 d at 0.02 m/s) with ``[output] dumps =
#: ["bulk", "contacts"]``: ``run.json``, ``case.toml``, ``in.shear.liggghts`` and the shear
#: stage's 5 frames (timesteps 0, 4673, ... 18692) of ``dumps/shear_grains.*.txt.gz`` (flowing
#: grains, type 1) and ``dumps/shear_contacts.*.txt.gz`` (``compute pair/gran/local pos id
#: force``, ~1550 contacts a frame, among them those with the base grains, ids not in the
#: grain dump); gzip'd, with the dump patterns of run.json ending in ``.gz``.
CONTACTS_RUN = str(DATA_DIR / "contacts_run")
