"""Four straight sides for a board's region: the outline fits of :mod:`signscene.signs.board`.

A board seen in a photo is a warped rectangle. :func:`fit_quad` takes the largest
quadrilateral of a region's convex hull (its corners, not the small steps where a header
band meets the body) and refits each side to the outline's pixels; :func:`quad_fit` says how
far a region is from it. Pixel convention: pixel centres at integer coordinates.
"""

from __future__ import annotations

import itertools

import cv2
import numpy as np

__all__ = ["closed_mask", "filled", "fit_quad", "largest_quad", "order_quad", "quad_error", "quad_fit"]


def order_quad(points: np.ndarray) -> np.ndarray:
    """Corners ordered top-left, top-right, bottom-right, bottom-left."""
    pts = np.asarray(points, dtype=np.float64).reshape(4, 2)
    centre = pts.mean(axis=0)
    angle = np.arctan2(pts[:, 1] - centre[1], pts[:, 0] - centre[0])
    pts = pts[np.argsort(angle)]  # clockwise on screen (y down), from the left
    start = int(np.argmin(pts.sum(axis=1)))
    return np.roll(pts, -start, axis=0)


def filled(region: np.ndarray) -> np.ndarray:
    """A region with its holes filled."""
    filled = np.zeros(region.shape, np.uint8)
    contours, _ = cv2.findContours(region.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    return filled.astype(bool)


def closed_mask(mask: np.ndarray, k: int) -> np.ndarray:
    """A morphological closing with a k x k square."""
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
    return cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, kernel).astype(bool)


def quad_fit(mask: np.ndarray) -> tuple[float, int]:
    """How far a region is from the quadrilateral fitted to it: 1 - IoU (0: a perfect warped
    rectangle) and the pixels in one but not the other."""
    quad = np.round(fit_quad(mask) - 0.5 + 0.5).astype(np.int32)
    poly = np.zeros(mask.shape, np.uint8)
    cv2.fillPoly(poly, [quad], 1)
    poly = poly.astype(bool)
    union = np.count_nonzero(poly | mask)
    inter = np.count_nonzero(poly & mask)
    return 1.0 - inter / max(1, union), union - inter


def quad_error(mask: np.ndarray) -> float:
    """1 - IoU of a region and the quadrilateral fitted to it (0: a perfect warped rectangle)."""
    return quad_fit(mask)[0]


def largest_quad(polygon: np.ndarray) -> np.ndarray:
    """The four vertices of a convex polygon that span the largest area: a board's corners,
    not the small steps of its outline where a header band meets the body."""
    n = len(polygon)
    if n == 4:
        return polygon
    index = np.array(list(itertools.combinations(range(n), 4)))
    p = polygon[index]  # (m, 4, 2), each in the polygon's (convex) order
    x, y = p[..., 0], p[..., 1]
    area = 0.5 * np.abs((x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1))
    return p[int(np.argmax(area))]


def fit_quad(mask: np.ndarray) -> np.ndarray:
    """(4, 2) corners of a convex region: a 4-gon from its hull, each side refit to the outline."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    contour = max(contours, key=cv2.contourArea)
    hull = cv2.convexHull(contour)
    perimeter = cv2.arcLength(hull, True)
    approx = None
    for eps in (0.005, 0.01, 0.02, 0.04):
        candidate = cv2.approxPolyDP(hull, eps * perimeter, True).reshape(-1, 2)
        if 4 <= len(candidate) <= 16:
            approx = largest_quad(candidate.astype(np.float64))
            break
    if approx is None:
        approx = cv2.boxPoints(cv2.minAreaRect(hull))
    quad = order_quad(approx)
    points = contour.reshape(-1, 2).astype(np.float64)
    sides = []
    for a, b in zip(quad, np.roll(quad, -1, axis=0), strict=True):
        d = b - a
        length = float(np.linalg.norm(d))
        if length < 4:
            return quad
        u = d / length
        t = (points - a) @ u
        off = (points - a) @ np.array([-u[1], u[0]])
        near = (np.abs(off) < max(2.0, 0.02 * length)) & (t > 0.1 * length) & (t < 0.9 * length)
        if np.count_nonzero(near) < 5:
            sides.append((a, u))
            continue
        vx, vy, x0, y0 = cv2.fitLine(points[near].astype(np.float32), cv2.DIST_HUBER, 0, 0.01, 0.01).ravel()
        sides.append((np.array([x0, y0], np.float64), np.array([vx, vy], np.float64)))
    corners = []
    for i, (p2, u2) in enumerate(sides):
        p1, u1 = sides[i - 1]
        m = np.array([u1, -u2]).T
        if abs(np.linalg.det(m)) < 1e-6:
            return quad
        s = np.linalg.solve(m, p2 - p1)
        corners.append(p1 + s[0] * u1)
    refined = np.array(corners, np.float64)
    # The outline runs along the boundary pixels' centres, half a pixel inside the edge.
    centre = refined.mean(axis=0)
    if np.abs(refined - quad).max() > 0.1 * max(mask.shape):
        refined = quad
    return refined + (refined - centre) / np.maximum(1.0, np.linalg.norm(refined - centre, axis=1, keepdims=True)) * 0.5 * np.sqrt(2)
