"""WKT and GeoJSON part files (a Polygon's exterior ring, through shapely)."""

from __future__ import annotations

from pathlib import Path

from formclosure.readers.common import MAX_ENTITIES, fail, polygon


def geojson_part(path: Path, data: dict):
    kind = data.get("type")
    if kind == "FeatureCollection":
        feats = data.get("features") or []
        if not isinstance(feats, list) or not feats:
            raise fail(path, "the FeatureCollection has no features")
        data = feats[0]
        kind = data.get("type") if isinstance(data, dict) else None
    if kind == "Feature":
        data = data.get("geometry") or {}
    if not isinstance(data, dict):
        raise fail(path, "the GeoJSON geometry must be an object")
    from shapely.geometry import shape

    try:
        geom = shape(data)
    except RecursionError:
        raise fail(path, "the GeoJSON geometry nests too deeply") from None
    except Exception as exc:  # shapely raises several types on malformed geometry
        raise fail(path, f"not a usable GeoJSON geometry ({_reason(exc)})") from None
    return _exterior(path, geom)


def read_wkt(path: Path, text: str, chord_tolerance: float):
    from shapely import wkt

    try:
        geom = wkt.loads(text)
    except RecursionError:
        raise fail(path, "the WKT nests too deeply") from None
    except Exception as exc:  # GEOS parse errors, and others on crafted input
        raise fail(path, f"not valid WKT ({_reason(exc)})") from None
    return _exterior(path, geom)


def _reason(exc: Exception) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 120 else text[:117] + "..."


def _exterior(path: Path, geom):
    notes = []
    if geom.geom_type == "MultiPolygon":
        parts = list(geom.geoms)
        if not parts:
            raise fail(path, "the MultiPolygon is empty")
        geom = max(parts, key=lambda g: g.area)
        notes.append(f"{len(parts)} polygons; using the one with the largest area")
    if geom.geom_type != "Polygon":
        raise fail(path, f"expected a Polygon, found a {geom.geom_type}")
    if geom.is_empty:
        raise fail(path, "the Polygon is empty")
    coords = list(geom.exterior.coords)[:-1]
    if len(coords) > MAX_ENTITIES:
        raise fail(path, f"the ring has {len(coords)} vertices; the limit is {MAX_ENTITIES}")
    if len(geom.interiors):
        notes.append(f"{len(geom.interiors)} holes ignored: contacts go on the exterior ring")
    return polygon(path, coords), notes
