"""Record a motion as one self-contained meshcat HTML file, without a display or a browser.

Needs the ``view`` extra (``pip install "payload-capacity[view]"``, i.e. meshcat). The
recorder starts no server and opens no port: meshcat's visualizer sends its commands to an
in-process scene recorder that keeps the scene tree as meshcat's server does, and writes the
same static HTML (meshcat's viewer script and the scene, all embedded: open it in any browser,
offline). Nothing is left running, whatever interrupts it. It never waits for a browser.

Meshes named by ``package://PKG/PATH`` are looked for as ``DIR/PKG/PATH`` in the arm's
package directories; a path that leaves ``DIR/PKG`` (``package://x/../../etc/passwd``) is
refused, and a missing mesh is reported before anything is computed
(:func:`check_recordable`).
"""

from __future__ import annotations

import base64
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .arm import Arm
from .checks import payload_mass
from .exceptions import DimensionError, RobotError
from .files import write_text_atomic

STEEL_DENSITY = 7850.0
"""kg/m^3: the payload is drawn as a steel sphere of its mass."""


class ViewerUnavailable(RobotError):
    """meshcat is not installed."""


def _meshcat():
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
    except ImportError as exc:
        raise ViewerUnavailable(
            "recording needs meshcat: pip install 'payload-capacity[view]' (or pip install meshcat)"
        ) from exc
    return meshcat


def payload_radius(mass: float) -> float:
    """Radius (m) of a steel sphere of ``mass`` kg, at least 1 cm so that it shows."""
    return max(0.01, (3.0 * max(mass, 0.0) / (4.0 * math.pi * STEEL_DENSITY)) ** (1.0 / 3.0))


@dataclass(frozen=True)
class Recording:
    """What :func:`record_html` wrote: the file, its frames and its size (bytes)."""

    path: Path
    frames: int
    fps: float
    size: int


class _SceneRecorder:
    """Stands in for meshcat's viewer window: keeps the scene tree in this process, as
    meshcat's server does, and makes the static HTML from it. No server, no socket."""

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.web_url = ""

    def send(self, command: object) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()  # type: ignore[attr-defined]
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        blob = umsgpack.packb(data)
        if kind == "set_transform":
            find_node(self.tree, path).transform = blob
        elif kind == "set_object":
            find_node(self.tree, path).object = blob
            find_node(self.tree, path).properties = []
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(blob)
        elif kind == "set_animation":
            find_node(self.tree, path).animation = blob
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                if path[-1] in parent:
                    del parent[path[-1]]
            else:
                self.tree = SceneTree()

    def get_scene(self) -> str:
        """The static HTML of the scene (meshcat's own format)."""
        from meshcat.servers.tree import walk

        blobs = []
        for node in walk(self.tree):
            if node.object is not None:
                blobs.append(node.object)
            blobs.extend(node.properties)
            if node.transform is not None:
                blobs.append(node.transform)
            if node.animation is not None:
                blobs.append(node.animation)
        commands = "".join(_FETCH.format(base64.b64encode(b).decode("ascii")) for b in blobs)
        return _HTML.format(viewer=_viewer_script(), commands=commands)


_FETCH = """
fetch("data:application/octet-binary;base64,{}")
    .then(res => res.arrayBuffer())
    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));
"""
_HTML = """<!DOCTYPE html>
<html>
  <head> <meta charset=utf-8> <title>MeshCat</title> </head>
  <body>
    <div id="meshcat-pane"></div>
    <script>
{viewer}
    </script>
    <script>
      var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
    </script>
    <style>
      body {{margin: 0; }}
      #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
    </style>
    <script id="embedded-json"></script>
  </body>
</html>
"""


def _viewer_script() -> str:
    import meshcat

    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return path.read_text(encoding="utf-8")


def _mesh_files(arm: Arm) -> list[str]:
    root = ET.fromstring(arm.urdf_xml or "<robot/>")
    return [
        m.get("filename", "")
        for link in root.findall("link")
        for visual in link.findall("visual")
        for m in visual.iter("mesh")
    ]


_ANYWHERE = "meshes_anywhere=True (--meshes-anywhere)"


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def resolve_mesh(
    uri: str,
    package_dirs: Sequence[str],
    base: str | Path | None = None,
    *,
    anywhere: bool = False,
) -> Path:
    """The file of a mesh URI: ``package://PKG/PATH`` as ``DIR/PKG/PATH`` for the first
    package directory that has it, never outside ``DIR/PKG`` (``PKG`` a plain name, ``DIR/PKG``
    not a symlink out of ``DIR``); ``file://`` and plain paths relative to ``base`` (the
    URDF's folder), never out of it. An absolute path, a relative one that climbs out of
    ``base`` and a package directory that links out of ``DIR`` are refused unless
    ``anywhere``. Raises :class:`RobotError` naming the URI."""
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        package, _, relative = rest.partition("/")
        if not package or not relative:
            raise RobotError(f"mesh {uri!r} is not of the form package://PKG/PATH")
        if package in (".", "..") or "\\" in package:
            raise RobotError(f"mesh {uri!r}: {package!r} is not a package name")
        for folder in package_dirs:
            top = Path(os.path.realpath(folder))
            root = Path(os.path.realpath(Path(folder) / package))
            if not anywhere and root.exists() and not _inside(root, top):
                raise RobotError(
                    f"mesh {uri!r}: the package directory {Path(folder) / package} links out of "
                    f"{folder} (to {root}); allowed with {_ANYWHERE}"
                )
            candidate = Path(os.path.realpath(root / relative))
            if not _inside(candidate, root) or candidate == root:
                raise RobotError(f"mesh {uri!r} points outside its package directory {root}")
            if candidate.is_file():
                return candidate
        raise RobotError(
            f"mesh {uri!r} not found in the package directories {list(package_dirs)}; "
            "give the folder that holds the package (--package-dir / package_dirs=)"
        )
    path = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
    if path.is_absolute() and not anywhere:
        raise RobotError(
            f"mesh {uri!r} is an absolute path, outside the URDF's folder; allowed with {_ANYWHERE}"
        )
    if not path.is_absolute() and base is not None:
        path = Path(base) / path
        inside = _inside(Path(os.path.realpath(path)), Path(os.path.realpath(base)))
        if not (inside or anywhere):
            raise RobotError(
                f"mesh {uri!r} leaves the URDF's folder {base}; allowed with {_ANYWHERE}"
            )
    if not path.is_file():
        raise RobotError(f"mesh {uri!r} not found ({path})")
    return path


def _is_mjcf(arm: Arm) -> bool:
    return arm.urdf_xml is None and arm.provenance.actuators is not None


def _mjcf_mesh_files(path: Path) -> list[str]:
    """The MJCF's mesh files as its compiler finds them: ``meshdir`` (else ``assetdir``)
    joined to each ``<mesh file>``, relative to the file's folder."""
    from .mjcf import read_model

    root, _ = read_model(path)
    compiler = root.find("compiler")
    folder = ""
    if compiler is not None:
        folder = compiler.get("meshdir") or compiler.get("assetdir") or ""
    return [
        str(Path(folder) / m.get("file", "")) if folder else m.get("file", "")
        for asset in root.iter("asset")
        for m in asset.iter("mesh")
        if m.get("file")
    ]


def check_recordable(arm: Arm, *, meshes_anywhere: bool = False) -> None:
    """Raise :class:`RobotError` (or :class:`ViewerUnavailable`) unless :func:`record_html`
    can draw this arm: meshcat is installed, every mesh is found within its package (or the
    URDF's or MJCF's folder; anywhere with ``meshes_anywhere``, :func:`resolve_mesh`)."""
    _meshcat()
    base = Path(arm.source).parent if arm.source else None
    if _is_mjcf(arm):
        for uri in _mjcf_mesh_files(Path(arm.source)):
            resolve_mesh(uri, (), base, anywhere=meshes_anywhere)
        return
    if arm.urdf_xml is None:
        raise RobotError("this arm was not built from a URDF: no visual geometry to record")
    for uri in _mesh_files(arm):
        resolve_mesh(uri, arm.package_dirs, base, anywhere=meshes_anywhere)


def _visual_model(arm: Arm, meshes_anywhere: bool = False) -> pin.GeometryModel:
    check_recordable(arm, meshes_anywhere=meshes_anywhere)
    try:
        if _is_mjcf(arm):
            return _mjcf_visual_model(arm)
        return pin.buildGeomFromUrdfString(
            arm.model, arm.urdf_xml, pin.GeometryType.VISUAL, package_dirs=arm.package_dirs
        )
    except (RuntimeError, ValueError) as exc:
        raise RobotError(f"cannot load the visual geometry of {arm.source}: {exc}") from exc


def _mjcf_visual_model(arm: Arm) -> pin.GeometryModel:
    """The MJCF's geoms (Pinocchio's ``buildGeomFromMJCF``) on the model it was read as,
    reduced as the arm's was (its locked joints at their values)."""
    from .mjcf import parser_file

    with parser_file(arm.source) as path:
        full = pin.buildModelFromMJCF(path)
        visual = pin.buildGeomFromMJCF(full, path, pin.GeometryType.VISUAL)
    locked = arm.locked
    if not locked:
        return visual
    q_ref = pin.neutral(full)
    ids = []
    for name, value in locked.items():
        j = full.getJointId(name)
        q_ref[full.joints[j].idx_q] = float(value)
        ids.append(j)
    _, reduced = pin.buildReducedModel(full, visual, sorted(ids), q_ref)
    return reduced


MAX_FACES = 20000
"""Triangles a visual mesh keeps in a recording: a mesh with more is decimated (vertex
clustering) to at most this many, so that a recording of an example-robot-data arm stays
under 10 MB."""


def mesh_arrays(geometry_object: pin.GeometryObject) -> tuple[np.ndarray, np.ndarray] | None:
    """(vertices (N, 3), faces (M, 3)) of a mesh as Pinocchio loaded it (its BVH, in the
    mesh file's own units: the geometry's scale is taken off, as the viewer applies it), or
    None for a primitive shape."""
    geometry = geometry_object.geometry
    if not hasattr(geometry, "num_tris") or geometry.num_tris == 0:
        return None
    faces = np.empty((geometry.num_tris, 3), dtype=np.int64)
    for k in range(geometry.num_tris):
        tri = geometry.tri_indices(k)
        faces[k] = (tri[0], tri[1], tri[2])
    scale = np.asarray(geometry_object.meshScale, dtype=float)
    vertices = np.asarray(geometry.vertices(), dtype=float) / np.where(scale == 0, 1.0, scale)
    return vertices, faces


def decimate(vertices: np.ndarray, faces: np.ndarray, max_faces: int = MAX_FACES):
    """At most ``max_faces`` triangles by vertex clustering: the vertices merged per cell of
    a grid (each cluster at its mean), the triangles that collapse dropped; the grid made
    coarser until few enough remain. A mesh within the bound is returned as it is."""
    if faces.shape[0] <= max_faces:
        return vertices, faces
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    span = float(np.max(high - low)) or 1.0
    cells = 2.0 * np.sqrt(max_faces)  # per axis, refined down below
    while True:
        h = span / cells
        keys = np.floor((vertices - low) / h).astype(np.int64)
        _, cluster, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
        cluster = cluster.reshape(-1)
        merged = np.zeros((counts.shape[0], 3))
        np.add.at(merged, cluster, vertices)
        merged /= counts[:, None]
        f = cluster[faces]
        keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
        f = np.unique(np.sort(f[keep], axis=1), axis=0, return_index=True)[1]
        kept = cluster[faces][keep][np.sort(f)]
        if kept.shape[0] <= max_faces or cells < 4:
            return merged, kept
        cells *= 0.8


def _compact_visualizer():
    """Pinocchio's meshcat visualizer drawing each mesh as one binary triangle buffer (the
    mesh Pinocchio loaded, decimated to :data:`MAX_FACES`) instead of embedding its file:
    a COLLADA file's text is several times its triangles' size."""
    import meshcat.geometry as mg
    from pinocchio.visualize import MeshcatVisualizer

    class CompactVisualizer(MeshcatVisualizer):
        def loadMeshFromFile(self, geometry_object):  # Pinocchio's name
            arrays = mesh_arrays(geometry_object)
            if arrays is None:
                return super().loadMeshFromFile(geometry_object)
            vertices, faces = decimate(*arrays)
            return mg.TriangularMeshGeometry(vertices, faces)

    return CompactVisualizer


def _frames(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the samples shown at ``fps`` frames per second of simulated time."""
    if t.shape[0] == 1:
        return np.zeros(1, dtype=int)
    times = np.arange(t[0], t[-1] + 0.5 / fps, 1.0 / fps)
    return np.unique(np.clip(np.searchsorted(t, times), 0, t.shape[0] - 1))


def _recording(arm: Arm, t: object, q: object, fps: float, payload: float | None):
    """:func:`record_html`'s ``t``, ``q`` and ``payload`` checked (and ``fps``)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape != (t.shape[0], arm.nq):
        raise DimensionError(
            f"q must have shape ({t.shape[0]}, {arm.nq}) to match t, got {q.shape}"
        )
    if not (math.isfinite(fps) and fps > 0):
        raise RobotError(f"fps must be > 0, got {fps!r}")
    if not t.size or not np.isfinite(t).all() or np.any(np.diff(t) < 0):
        raise DimensionError(
            f"t must be one or more finite times that do not decrease, got {t.size}"
            + (f" from {t[0]:g} to {t[-1]:g} s" if t.size else "")
        )
    if payload is not None:
        payload = payload_mass(payload)
    return t, q, payload


def record_html(
    arm: Arm,
    t: Sequence[float] | np.ndarray,
    q: np.ndarray,
    path: str | Path,
    payload: float | None = None,
    *,
    fps: float = 30.0,
    path_color: int = 0xE8590C,
    camera: Sequence[float] | None = None,
    repetitions: int = 1,
    meshes_anywhere: bool = False,
) -> Recording:
    """Write the animation of a motion ``q`` (N, nq) at times ``t`` (N,) s to ``path`` (HTML).

    The arm is drawn from its URDF visual geometry, the payload (if ``payload`` kg is given)
    as a steel sphere of that mass at the payload frame, and the payload frame's path as a
    line. ``camera`` is the camera position in the world (m); by default it looks at the x-z
    plane from -y. The file is written atomically. Meshes are read only from their package
    or the URDF's folder unless ``meshes_anywhere`` (:func:`resolve_mesh`).
    """
    meshcat = _meshcat()
    from meshcat import animation, geometry

    t, q, payload = _recording(arm, t, q, fps, payload)
    visual = _visual_model(arm, meshes_anywhere)
    positions = arm.payload_positions(q)
    frames = _frames(t, fps)

    vis = meshcat.Visualizer(window=_SceneRecorder())
    # no collision model: it would embed every mesh a second time, never shown
    viz = _compact_visualizer()(arm.model, pin.GeometryModel(), visual)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=arm.name)
    vis["/Background"].set_property("top_color", [0.97, 0.97, 0.97])
    vis["/Background"].set_property("bottom_color", [0.85, 0.87, 0.9])
    vis["/Grid"].set_property("visible", False)
    if positions.shape[0] > 1:
        vis["payload_path"].set_object(
            geometry.Line(
                geometry.PointsGeometry(positions.T.astype(np.float32)),
                geometry.LineBasicMaterial(color=path_color, linewidth=2),
            )
        )
    if payload is not None:
        vis["payload_mass"].set_object(
            geometry.Sphere(payload_radius(payload)),
            geometry.MeshLambertMaterial(color=0xF08C00, opacity=0.9),
        )
    cam = np.asarray(camera if camera is not None else _default_camera(positions), float)
    # meshcat's camera is y-up: world (x, y, z) is (x, z, -y) in its frame
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(cam[0]), float(cam[2]), float(-cam[1])]
    )
    anim = animation.Animation(default_framerate=fps)
    viewer = viz.viewer
    for k, i in enumerate(frames):
        with anim.at_frame(vis, k) as frame:
            viz.viewer = frame
            viz.display(q[i])
            if payload is not None:
                pose = np.eye(4)
                pose[:3, 3] = positions[i]
                frame["payload_mass"].set_transform(pose)
    viz.viewer = viewer
    # a first static pose, for viewers that do not play the animation
    viz.display(q[frames[0]])
    vis.set_animation(anim, play=True, repetitions=repetitions)
    html = vis.static_html()
    out = write_text_atomic(path, html)
    return Recording(out, len(frames), fps, len(html))


def _default_camera(positions: np.ndarray) -> np.ndarray:
    """Look at the motion from -y, a little from above (the x-z plane of a planar arm)."""
    span = float(np.ptp(positions, axis=0).max()) if positions.shape[0] > 1 else 0.5
    reach = max(1.2, 3.0 * span)
    centre = 0.5 * positions.mean(axis=0)  # between the base and the payload
    return np.array([centre[0], centre[1] - reach, centre[2] + 0.15 * reach])


def record_simulation(result: object, path: str | Path, **options: object) -> Recording:
    """:func:`record_html` of a :class:`adaptive.SimulationResult` with its payload."""
    return record_html(
        result.arm,  # type: ignore[attr-defined]
        result.t,  # type: ignore[attr-defined]
        result.q,  # type: ignore[attr-defined]
        path,
        payload=result.payload,  # type: ignore[attr-defined]
        **options,  # type: ignore[arg-type]
    )
