"""The default segmenter: no weights, RGB-D tabletop scenes (simulated or real cameras).

1. Table: RANSAC plane fit on the depth point cloud; what stands above it (between
   `min_height` and `max_height`, inside the table's image region) is foreground.
2. Geometry: neighbouring pixels are cut apart where the depth steps (more than the pixel
   footprint allows, so steep but continuous surfaces stay whole) or where the surface folds
   inward (a concave crease, from normals: where an object meets another, or the table).
   What no cut separates forms one connected piece.
3. Colour: each piece is over-segmented by colour (k-means in Lab, lightness down-weighted so
   shading does not split a surface) into regions, which are merged again, cheapest first,
   when their shared border is mostly smooth (neither steps nor creases), when their colours
   are alike and the border is not mostly a depth step, or when the smaller one is an attached
   part (its border with the other is a large share of its outline, with few steps: a cap, a
   head, a handle). Colour says where candidate borders run; depth says whether they separate
   objects. Touching objects whose shared border is smooth and alike in colour stay merged.
4. Rim: the lowest few millimetres of each object (below `min_height`) are recovered where
   their colour is unlike the table's.
5. With prompts (a pinch in registration): the whole object under them. The segment under the
   prompt grows by the neighbours that cannot stand on the table by themselves, being parts of
   it: a piece that floats and rests over it (seen from above the table, inside its footprint:
   a cabin on its chassis, a cap), or a small piece next to it, most attached to it and within
   2 cm of its footprint (a wheel, a bumper). An object beside it stays apart even when it
   touches it, hides its foot or lies against it (`prompt_whole_object`; tests in
   tests/test_segmentation_whole_object.py; chosen on `bench registration --set dev`).

Thresholds were chosen on rendered scenes with seeds 0-19 (bench seeds start at 1000).
Without depth, the table is the image's dominant colour and only the colour steps apply: fine
for separated objects on a plain table, weak on clutter and multi-coloured objects.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np
from scipy.ndimage import find_objects

from graspdiagram.errors import PerceptionError
from graspdiagram.perception.segmentation.base import (
    check_images,
    make_segment,
    parse_points,
    segments_from_labels,
    select_by_points,
    valid_depth,
)
from graspdiagram.values import CameraIntrinsics, Segment


@dataclass
class TabletopConfig:
    # table plane
    plane_iterations: int = 120
    plane_samples: int = 2500  # points the RANSAC hypotheses are scored on
    plane_tolerance: float = 0.004  # metres, plus plane_tolerance_rel * depth
    plane_tolerance_rel: float = 0.004
    min_height: float = 0.004  # metres above the plane to count as an object
    max_height: float = 0.5  # higher points (people, walls) are not objects on the table
    # depth jumps between neighbouring pixels: > jump_min + jump_px * (pixel footprint)
    jump_min: float = 0.004
    jump_px: float = 6.0
    crease_angle_deg: float = 35.0  # concave folds sharper than this separate surfaces
    normal_baseline_px: int = 2  # normals from points this many pixels apart
    # colour over-segmentation and merging
    max_colors: int = 6
    lightness_weight: float = 0.5  # Lab L* weight against a*, b* (shading changes L* most)
    same_color_distance: float = 8.0  # Lab distance (L* down-weighted) for "alike colours"
    smooth_border_fraction: float = 0.25  # borders with fewer steps+creases than this join
    same_color_step_fraction: float = 0.3  # alike colours: joined unless mostly depth steps
    part_step_fraction: float = 0.3  # an attached part: few depth steps along the border ...
    part_enclosure: float = 0.35  # ... which is this much of the part's outline
    region_min_px: int = 30  # colour regions smaller than this join a neighbour
    # output
    min_area_px: int = 120  # at 640x480; scaled with the image area
    prompt_radius_px: float = 20.0  # prompts this near a segment select it
    # With prompts, the whole object under them: the selected segment grown by the neighbouring
    # segments (gaps up to prompt_bridge_px) that cannot be objects of their own, being parts of
    # it: one whose lowest point floats prompt_float_height above the table (a cap, a cabin, a
    # head: held by what it touches), or a small one (under prompt_part_area of the object so
    # far) that shares prompt_part_enclosure of its outline with it, more than with any other
    # segment, and lies near its footprint (a wheel); and, while all of it floats, the neighbour
    # it touches most (what holds it). A floating piece joins only what it rests over (below).
    # An object standing beside it on the table stays apart. False: the one segment under the
    # prompts (as before 2026-12-20).
    prompt_whole_object: bool = True
    prompt_bridge_px: int = 2
    prompt_float_height: float = 0.015
    prompt_part_area: float = 0.5
    prompt_part_enclosure: float = 0.25
    prompt_float_enclosure: float = 0.4  # a floating part shares this much of its outline with it
    prompt_behind_fraction: float = 0.3  # a neighbour this much behind it at their border hides it
    # a floating piece is held by a neighbour only when it rests over it: this share of its
    # points lie, seen from above the table, inside the neighbour's footprint (its points'
    # convex hull on the table plane, grown by prompt_support_margin). A cabin lies over its
    # chassis; an object whose foot is hidden behind another stands beside it.
    prompt_support_fraction: float = 0.3
    prompt_support_margin: float = 0.005  # m
    # a small part lies next to the object, not beside it: half of its points within this of the
    # object's footprint (a wheel under a chassis; not a tool lying against a mug's side)
    prompt_part_reach: float = 0.02  # m
    rim_px: int = 4  # how far the table-colour test may grow a segment downward
    table_color_sigma: float = 3.5  # "unlike the table" = this many standard deviations
    seed: int = 0


class TabletopSegmenter:
    """Plane fit + depth-jump clustering + colour refinement (see the module docstring)."""

    name = "tabletop"

    def __init__(self, config: TabletopConfig | None = None):
        self.config = config or TabletopConfig()

    # ---- the interface -------------------------------------------------------------------

    def segment(
        self,
        rgb: np.ndarray,
        depth: np.ndarray | None = None,
        intrinsics: CameraIntrinsics | None = None,
        points: Sequence[Sequence[float]] | None = None,
        exclude_mask: np.ndarray | None = None,
    ) -> list[Segment]:
        rgb, depth = check_images(rgb, depth)
        if depth is not None and intrinsics is None:
            raise PerceptionError(
                "a depth image was given without camera intrinsics",
                "pass the intrinsics (fx, fy, cx, cy) of the camera that took the depth image",
            )
        prompts = parse_points(points, rgb.shape[:2])
        labels, height, ground = self._labels(rgb, depth, intrinsics, exclude_mask)
        segments = segments_from_labels(labels, rgb, depth, intrinsics, self.name)
        if prompts is not None:
            chosen = select_by_points(segments, prompts, self.config.prompt_radius_px)
            if chosen and self.config.prompt_whole_object:
                chosen = [self.whole_object(labels, height, ground, chosen[0], rgb, depth, intrinsics)]
            return chosen
        return segments

    def whole_object(self, labels: np.ndarray, height: np.ndarray | None, ground: np.ndarray | None,
                     chosen: Segment, rgb: np.ndarray, depth: np.ndarray | None,
                     intrinsics: CameraIntrinsics | None) -> Segment:
        """`chosen` grown by the neighbouring segments of `labels` that are parts of the same
        object (see TabletopConfig.prompt_whole_object); `height`: each pixel's height above the
        table (m), `ground`: its (H, W, 2) coordinates on the table plane (m); both None without
        depth (then nothing tells a part from a neighbour: `chosen` as it is)."""
        cfg = self.config
        members = set(np.unique(labels[chosen.mask]).tolist()) - {0}
        if not members or labels.max() <= 1:
            return chosen
        n = int(labels.max()) + 1
        area = np.bincount(labels.ravel(), minlength=n).astype(float)
        b = max(cfg.prompt_bridge_px, 1)
        kernel = np.ones((2 * b + 1, 2 * b + 1), np.uint8)
        low = np.full(n, -np.inf)
        if height is not None:
            for k, sl in enumerate(find_objects(labels), start=1):
                if sl is not None:
                    h = height[sl][labels[sl] == k]
                    h = h[np.isfinite(h)]
                    low[k] = float(np.percentile(h, 3)) if len(h) else -np.inf
        outline = np.zeros(n)
        for k, sl in enumerate(find_objects(labels), start=1):
            if sl is not None:
                m = (labels[sl] == k).astype(np.uint8)
                outline[k] = float(m.sum() - cv2.erode(np.pad(m, 1), np.ones((3, 3), np.uint8))[1:-1, 1:-1].sum())
        while True:
            current = np.isin(labels, list(members))
            near = cv2.dilate(current.astype(np.uint8), kernel).astype(bool) & ~current & (labels > 0)
            shared = np.bincount(labels[near], minlength=n).astype(float)
            size = area[list(members)].sum()
            added = False
            if shared[1:].any() and min(low[k] for k in members) > cfg.prompt_float_height:
                # all of it floats: it is held by what it touches most (a cabin by its chassis),
                # unless that hides it (its lower part may stand on the table behind that)
                k = int(np.argmax(shared[1:])) + 1
                if (shared[k] >= cfg.prompt_float_enclosure * min(outline[k], outline[list(members)].sum())
                        and _behind_fraction(current, labels == k, depth, kernel) < cfg.prompt_behind_fraction
                        and self._rests_on(current, labels == k, ground)):
                    members.add(k)
                    continue
            for k in np.flatnonzero(shared > 0):
                if k == 0 or k in members:
                    continue
                # floating, and not hidden behind it (an occluded object's foot may be unseen)
                floats = (low[k] > cfg.prompt_float_height and shared[k] >= cfg.prompt_float_enclosure * outline[k]
                          and _behind_fraction(labels == k, current, depth, kernel) < cfg.prompt_behind_fraction
                          and self._rests_on(labels == k, current, ground))
                part = (area[k] < cfg.prompt_part_area * size and shared[k] >= cfg.prompt_part_enclosure * outline[k]
                        and _most_attached_to(labels, int(k), members, kernel)
                        and _share_over(labels == k, current, ground, cfg.prompt_part_reach) >= 0.5)
                if floats or part:
                    members.add(int(k))
                    added = True
            if not added:
                break
        if len(members) <= 1:
            return chosen
        return make_segment(np.isin(labels, list(members)), rgb, depth, intrinsics, score=chosen.score,
                            source=self.name)

    def _rests_on(self, upper: np.ndarray, lower: np.ndarray, ground: np.ndarray | None) -> bool:
        """Whether prompt_support_fraction of `upper`'s points lie over `lower`'s footprint on
        the table plane (see TabletopConfig.prompt_support_fraction)."""
        cfg = self.config
        return _share_over(upper, lower, ground, cfg.prompt_support_margin) >= cfg.prompt_support_fraction

    def label_image(
        self,
        rgb: np.ndarray,
        depth: np.ndarray | None,
        intrinsics: CameraIntrinsics | None,
        exclude_mask: np.ndarray | None = None,
    ) -> np.ndarray:
        """(H, W) int32: 0 for table/background, 1..N for the segments."""
        return self._labels(rgb, depth, intrinsics, exclude_mask)[0]

    def _labels(self, rgb, depth, intrinsics, exclude_mask=None):
        """The label image, each pixel's height above the table (m) and its (H, W, 2)
        coordinates on the table plane (m); the last two None without depth."""
        cfg = self.config
        h, w = rgb.shape[:2]
        lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).astype(np.float32)
        lab[..., 0] *= 100.0 / 255.0  # OpenCV's 8-bit Lab: L in 0..255, a/b offset by 128
        lab[..., 1:] -= 128.0
        exclude = np.zeros((h, w), bool) if exclude_mask is None else np.asarray(exclude_mask, bool)
        if exclude.shape != (h, w):
            raise PerceptionError(
                f"exclude mask is {exclude.shape}, the image is {(h, w)}",
                "pass a mask the size of the image",
            )
        scale = (h * w) / (640.0 * 480.0)
        min_area = max(int(cfg.min_area_px * scale), 10)
        if depth is not None:
            fg, table, height, pts, ground = self._foreground_from_depth(depth, intrinsics)
        else:
            fg, table = self._foreground_from_colour(lab)
            height = pts = ground = None
        fg &= ~exclude
        labels = np.zeros((h, w), np.int32)
        if not fg.any():
            return labels, height, ground
        table_colour = _colour_stats(_features(lab[table], cfg.lightness_weight)) if table.any() else None
        # everything below works on the foreground's bounding box (plus a margin): far cheaper
        rows, cols = np.flatnonzero(fg.any(axis=1)), np.flatnonzero(fg.any(axis=0))
        m = cfg.rim_px + 2 * cfg.normal_baseline_px + 4
        box = (slice(max(rows[0] - m, 0), rows[-1] + m + 1), slice(max(cols[0] - m, 0), cols[-1] + m + 1))
        lab_b, fg_b, excl_b = lab[box], fg[box], exclude[box]
        if depth is not None:
            steps, creases = self._depth_jumps(pts[box], intrinsics)
            depth_b, height_b = depth[box], height[box]
        else:
            hb, wb = fg_b.shape
            steps = (np.zeros((hb, wb - 1), bool), np.zeros((hb - 1, wb), bool))
            creases = steps
            depth_b = height_b = None
        cuts = (steps[0] | creases[0], steps[1] | creases[1])
        pieces = _pieces_without_jumps(fg_b, cuts[0], cuts[1], depth_b)
        regions = self._colour_regions(pieces, lab_b)
        regions = self._merge_regions(regions, lab_b, steps, creases)
        regions = self._grow_rim(regions, lab_b, table_colour, height_b, excl_b)
        labels[box] = _relabel_by_size(regions, min_area)
        return labels, height, ground

    def table_plane(self, depth: np.ndarray, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, float]:
        """The table plane in the camera frame: unit normal n (toward the camera) and d, with
        n . p + d the height of point p above the table."""
        depth = np.asarray(depth, np.float32)
        valid = valid_depth(depth)
        if valid.sum() < 100:
            raise PerceptionError(
                "the depth image has (almost) no valid readings",
                "check the depth camera: it must see the table (depth in metres, 0/NaN = none)",
            )
        v, u = np.nonzero(valid)
        return self._fit_table_plane(intrinsics.backproject(u, v, depth[v, u]))

    # ---- step 1: the table ---------------------------------------------------------------

    def _foreground_from_depth(self, depth: np.ndarray, intrinsics: CameraIntrinsics):
        cfg = self.config
        h, w = depth.shape
        valid = valid_depth(depth)
        if valid.sum() < 100:
            raise PerceptionError(
                "the depth image has (almost) no valid readings",
                "check the depth camera: it must see the table (depth in metres, 0/NaN = none)",
            )
        v, u = np.mgrid[0:h, 0:w].astype(np.float32)
        z = np.where(valid, depth, np.nan).astype(np.float32)
        pts = intrinsics.backproject(u, v, z).astype(np.float32)
        normal, offset = self._fit_table_plane(pts[valid])
        height = pts @ normal + offset
        height = np.where(valid, height, np.nan)
        tol = cfg.plane_tolerance + cfg.plane_tolerance_rel * z
        table = valid & (np.abs(height) < tol)
        region = _filled_hull(table)
        with np.errstate(invalid="ignore"):
            fg = valid & region & (height > cfg.min_height) & (height < cfg.max_height)
        # coordinates on the table plane: two axes orthogonal to its normal
        e1 = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        ground = pts @ np.stack([e1, np.cross(normal, e1)], axis=1).astype(np.float32)
        return fg, table, height, pts, ground

    def _fit_table_plane(self, points: np.ndarray) -> tuple[np.ndarray, float]:
        """Unit normal n (toward the camera) and offset d with n.p + d = height above the plane."""
        cfg = self.config
        rng = np.random.default_rng(cfg.seed)
        sample = points[rng.choice(len(points), min(cfg.plane_samples, len(points)), replace=False)]
        tol = cfg.plane_tolerance + cfg.plane_tolerance_rel * sample[:, 2]
        # all hypotheses at once: planes through random point triples, scored on the sample
        triples = sample[rng.integers(0, len(sample), (cfg.plane_iterations, 3))]
        normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
        norms = np.linalg.norm(normals, axis=1)
        ok = norms > 1e-9
        if not ok.any():
            raise PerceptionError(
                "no table plane found in the depth image",
                "point the camera at the table so that it fills a good part of the image",
            )
        normals, anchors = normals[ok] / norms[ok, None], triples[ok, 0]
        offsets = -(normals * anchors).sum(axis=1)
        counts = (np.abs(sample @ normals.T + offsets) < tol[:, None]).sum(axis=0)
        k = int(np.argmax(counts))
        best, best_count = (normals[k], anchors[k]), int(counts[k])
        n, a = best
        inliers = sample[np.abs((sample - a) @ n) < tol]
        centre = inliers.mean(axis=0)
        _, _, vt = np.linalg.svd(inliers - centre, full_matrices=False)
        n = vt[2]
        if n @ (-centre) < 0:  # orient the normal toward the camera (the camera is at 0)
            n = -n
        if best_count < 0.2 * len(sample):
            raise PerceptionError(
                f"the largest plane in the depth image covers only {best_count / len(sample):.0%} "
                "of it: no table in view",
                "point the camera at the table so that it fills a good part of the image",
            )
        return n, float(-n @ centre)

    def _foreground_from_colour(self, lab: np.ndarray):
        """Without depth: the table is the dominant colour; foreground is what differs from it."""
        cfg = self.config
        h, w = lab.shape[:2]
        feats = _features(lab.reshape(-1, 3), cfg.lightness_weight)
        rng = np.random.default_rng(cfg.seed)
        sample = feats[rng.choice(len(feats), min(20000, len(feats)), replace=False)]
        labels, centres = _kmeans(sample, 4, cfg.seed)
        dominant = np.argmax(np.bincount(labels, minlength=len(centres)))
        members = sample[labels == dominant]
        mean, std = members.mean(axis=0), members.std(axis=0) + 2.0
        dist = np.sqrt((((feats - mean) / std) ** 2).sum(axis=1)).reshape(h, w)
        table = dist < cfg.table_color_sigma
        region = _filled_hull(table)
        fg = region & ~table
        fg = cv2.morphologyEx(fg.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)) > 0
        return fg, table

    # ---- step 2: depth jumps -------------------------------------------------------------

    def _depth_jumps(self, pts: np.ndarray, intrinsics: CameraIntrinsics):
        """Where neighbouring pixels lie on different surfaces: (H, W-1) and (H-1, W) maps.

        A pair is cut when the depth steps by more than the pixel footprint allows (an
        occluding edge), or when the surface folds inward across it (a concave crease: where
        an object meets the table or another object; objects themselves are mostly convex).
        """
        cfg = self.config
        z = pts[..., 2]
        f = 0.5 * (intrinsics.fx + intrinsics.fy)

        def step(a, b):
            with np.errstate(invalid="ignore"):
                limit = cfg.jump_min + cfg.jump_px * np.fmin(a, b) / f
                return ~(np.abs(a - b) <= limit)  # NaN (no reading) counts as a jump

        steps = (step(z[:, :-1], z[:, 1:]), step(z[:-1, :], z[1:, :]))
        creases = (np.zeros(steps[0].shape, bool), np.zeros(steps[1].shape, bool))
        if cfg.crease_angle_deg < 180:
            normals = _normals(pts, cfg.normal_baseline_px)
            cos_limit = np.cos(np.radians(cfg.crease_angle_deg))
            s = cfg.normal_baseline_px
            creases = (
                _concave(pts, normals, axis=1, offset=s, cos_limit=cos_limit) & ~steps[0],
                _concave(pts, normals, axis=0, offset=s, cos_limit=cos_limit) & ~steps[1],
            )
        return steps, creases

    # ---- step 3: colour regions and merging ----------------------------------------------

    def _colour_regions(self, pieces: np.ndarray, lab: np.ndarray) -> np.ndarray:
        """Split each geometric piece into connected regions of one k-means colour."""
        cfg = self.config
        out = np.zeros(pieces.shape, np.int32)
        next_label = 1
        n_pieces = int(pieces.max())
        if n_pieces == 0:
            return out
        for k, (rs, cs) in enumerate(_label_boxes(pieces, n_pieces), start=1):
            if rs is None:
                continue
            mask = pieces[rs, cs] == k
            n = int(mask.sum())
            feats = _features(lab[rs, cs][mask], cfg.lightness_weight)
            n_colors = int(min(cfg.max_colors, max(1, n // (4 * cfg.region_min_px))))
            if n_colors > 1 and feats.std(axis=0).max() > 2.0:
                colors, _ = _kmeans(feats, n_colors, cfg.seed)
            else:
                colors = np.zeros(n, np.int32)
            color_img = np.full(mask.shape, -1, np.int32)
            color_img[mask] = colors
            sub = out[rs, cs]
            for c in np.unique(colors):
                count, comp = cv2.connectedComponents((color_img == c).astype(np.uint8), connectivity=4)
                sel = comp > 0
                sub[sel] = comp[sel] + next_label - 1
                next_label += count - 1
        return _absorb_small_regions(out, cfg.region_min_px, pieces)

    def _merge_regions(self, regions, lab, steps, creases) -> np.ndarray:
        """Agglomerate neighbouring regions that are one surface or one multi-coloured object.

        Greedy, cheapest pair first (a heap; a merge re-scores only the merged region's pairs).
        """
        cfg = self.config
        n = int(regions.max()) + 1
        if n <= 2:
            return regions
        flat = regions.ravel()
        feats = _features(lab.reshape(-1, 3), cfg.lightness_weight)
        count = np.bincount(flat, minlength=n).astype(float)
        sums = np.stack([np.bincount(flat, feats[:, i], minlength=n) for i in range(3)], 1)
        colour = [sums[i] / max(count[i], 1.0) for i in range(n)]
        # {(a, b): [pixel pairs, of which across a depth step, of which across a crease]};
        # label 0 (table, background) takes part so that perimeters add up
        border = _border_stats(regions, [steps, creases], with_background=True)
        perimeter = np.zeros(n)
        nbrs: list[set] = [set() for _ in range(n)]
        for (a, b), st in border.items():
            perimeter[a] += st[0]
            perimeter[b] += st[0]
            if a > 0:  # the background (0) only counts toward perimeters
                nbrs[a].add(b)
                nbrs[b].add(a)
        version = [0] * n
        parent = np.arange(n)
        heap: list = []

        def push(a, b):
            key = (min(a, b), max(a, b))
            st = border.get(key)
            if st is None or st[0] < 2:
                return
            cost = self._merge_cost(st, colour[key[0]], colour[key[1]],
                                    perimeter[key[0]], perimeter[key[1]])
            if cost is not None:
                heapq.heappush(heap, (cost, key[0], key[1], version[key[0]], version[key[1]]))

        for (a, b) in list(border):
            if a > 0:
                push(a, b)
        while heap:
            _, a, b, va, vb = heapq.heappop(heap)
            if parent[a] != a or parent[b] != b or version[a] != va or version[b] != vb:
                continue  # stale entry
            shared = border.pop((a, b))[0]
            parent[b] = a
            colour[a] = (colour[a] * count[a] + colour[b] * count[b]) / (count[a] + count[b])
            count[a] += count[b]
            perimeter[a] += perimeter[b] - 2 * shared
            version[a] += 1
            nbrs[a].discard(b)
            nbrs[b].discard(a)
            for c in nbrs[b]:
                st = border.pop((min(b, c), max(b, c)))
                nbrs[c].discard(b)
                key = (min(a, c), max(a, c))
                acc = border.setdefault(key, [0] * len(st))
                for i, v in enumerate(st):
                    acc[i] += v
                nbrs[a].add(c)
                nbrs[c].add(a)
            for c in nbrs[a]:
                push(a, c)
        roots = parent.copy()
        for i in range(n):  # resolve chains
            r = i
            while roots[r] != r:
                r = roots[r]
            roots[i] = r
        roots[0] = 0
        return roots[regions]

    def _merge_cost(self, stats, colour_a, colour_b, perimeter_a, perimeter_b) -> float | None:
        """How alike two neighbouring regions are (lower merges first); None keeps them apart."""
        cfg = self.config
        pairs, n_steps, n_creases = stats
        step_frac = n_steps / pairs
        crease_frac = n_creases / pairs
        d = colour_a - colour_b
        colour_gap = float(np.sqrt(d @ d))
        cut_frac = step_frac + crease_frac
        same_colour = colour_gap < cfg.same_color_distance
        # how much of the smaller region's outline this border is: a part attached to an
        # object (a cap, a head, a handle) shares much of its outline with it
        enclosure = pairs / max(min(perimeter_a, perimeter_b), 1.0)
        cost = cut_frac + colour_gap / (2 * cfg.same_color_distance)
        if cut_frac < cfg.smooth_border_fraction:
            return cost
        if same_colour and step_frac < cfg.same_color_step_fraction:
            return cost
        if step_frac < cfg.part_step_fraction and enclosure > cfg.part_enclosure:
            return cost + 1.0
        return None

    # ---- step 4: the rim near the table ---------------------------------------------------

    def _grow_rim(self, regions, lab, table_colour, height, exclude) -> np.ndarray:
        """Grow segments into adjacent low pixels whose colour is unlike the table's."""
        cfg = self.config
        if cfg.rim_px <= 0 or table_colour is None or regions.max() == 0:
            return regions
        feats = _features(lab, cfg.lightness_weight)
        mean, std = table_colour
        unlike_table = np.sqrt((((feats - mean) / std) ** 2).sum(axis=-1)) > cfg.table_color_sigma
        candidate = unlike_table & (regions == 0) & ~exclude
        if height is not None:
            with np.errstate(invalid="ignore"):
                candidate &= np.abs(height) <= cfg.min_height * 1.5
        out = regions.copy()
        kernel = np.ones((3, 3), np.uint8)
        for _ in range(cfg.rim_px):
            grown = cv2.dilate(out.astype(np.float32), kernel).astype(np.int32)  # max label nearby
            add = candidate & (out == 0) & (grown > 0)
            if not add.any():
                break
            out[add] = grown[add]
        return out


# ---- helpers ------------------------------------------------------------------------------


def _features(lab: np.ndarray, lightness_weight: float) -> np.ndarray:
    f = np.asarray(lab, np.float32).copy()
    f[..., 0] *= lightness_weight
    return f


def _colour_stats(feats: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and (floored) standard deviation of a colour sample."""
    return feats.mean(axis=0), feats.std(axis=0) + 1.5


def _kmeans(feats: np.ndarray, k: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    cv2.setRNGSeed(seed)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 0.5)
    _, labels, centres = cv2.kmeans(
        np.ascontiguousarray(feats, np.float32), k, None, criteria, 2, cv2.KMEANS_PP_CENTERS
    )
    return labels.ravel().astype(np.int32), centres


def _normals(pts: np.ndarray, s: int) -> np.ndarray:
    """Unit surface normals (toward the camera) from central differences s pixels wide."""
    du = np.full(pts.shape, np.nan, np.float32)
    dv = np.full(pts.shape, np.nan, np.float32)
    du[:, s:-s] = pts[:, 2 * s:] - pts[:, : -2 * s]
    dv[s:-s, :] = pts[2 * s :, :] - pts[: -2 * s, :]
    n = np.cross(dv, du)
    with np.errstate(invalid="ignore", divide="ignore"):
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        flip = (n * pts).sum(axis=-1) > 0  # the camera sits at the origin
    n[flip] *= -1
    return n


def _concave(pts, normals, axis: int, offset: int, cos_limit: float) -> np.ndarray:
    """Pairs (i, i+1) along `axis` across which the surface folds inward sharply.

    Compares the normals `offset` pixels to either side of the pair: a fold is concave when
    (n_a - n_b) . (p_a - p_b) < 0 (the normals point toward each other).
    """
    h, w = pts.shape[:2]
    out_shape = (h, w - 1) if axis == 1 else (h - 1, w)
    out = np.zeros(out_shape, bool)
    k = offset
    if axis == 1:
        if w <= 2 * k + 2:
            return out
        pa, pb = pts[:, : w - 1 - 2 * k], pts[:, 2 * k + 1 :]
        na, nb = normals[:, : w - 1 - 2 * k], normals[:, 2 * k + 1 :]
        target = (slice(None), slice(k, w - 1 - k))
    else:
        if h <= 2 * k + 2:
            return out
        pa, pb = pts[: h - 1 - 2 * k], pts[2 * k + 1 :]
        na, nb = normals[: h - 1 - 2 * k], normals[2 * k + 1 :]
        target = (slice(k, h - 1 - k), slice(None))
    with np.errstate(invalid="ignore"):
        cos = (na * nb).sum(axis=-1)
        concave = ((na - nb) * (pa - pb)).sum(axis=-1) < 0
        out[target] = concave & (cos < cos_limit)
    return out


def _most_attached_to(labels: np.ndarray, k: int, members: set, kernel: np.ndarray) -> bool:
    """Whether segment k borders the members (together) on more pixels than any other
    segment: a small piece between two objects is a part of the one it is most attached to."""
    near = cv2.dilate((labels == k).astype(np.uint8), kernel).astype(bool) & (labels > 0) & (labels != k)
    if not near.any():
        return False
    around = labels[near]
    inside = int(np.isin(around, list(members)).sum())
    others = np.bincount(around[~np.isin(around, list(members))])
    return inside > (int(others.max()) if others.size else 0)


def _share_over(upper: np.ndarray, lower: np.ndarray, ground: np.ndarray | None, grow: float) -> float:
    """The share of `upper`'s points that lie, on the table plane, inside `lower`'s footprint
    (the convex hull of its points) grown by `grow` metres; 0 without depth."""
    if ground is None:
        return 0.0
    # the footprint from the lower piece's inside: a border pixel of the upper one given to it
    # would stretch the hull under the upper one
    inner = cv2.erode(lower.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    a, b = ground[upper], ground[inner if inner.sum() >= 3 else lower]
    a, b = a[np.isfinite(a).all(axis=1)], b[np.isfinite(b).all(axis=1)]
    if len(a) == 0 or len(b) < 3:
        return 0.0
    hull = cv2.convexHull(b.astype(np.float32))
    inside = np.array([cv2.pointPolygonTest(hull, (float(x), float(y)), True) for x, y in _thin(a)])
    return float(np.mean(inside >= -grow))


def _thin(points: np.ndarray, limit: int = 400) -> np.ndarray:
    """At most `limit` of `points`, evenly strided (a footprint test needs no more)."""
    return points[:: max(1, len(points) // limit)]


def _behind_fraction(a: np.ndarray, b: np.ndarray, depth: np.ndarray | None, kernel: np.ndarray,
                     tolerance: float = 0.01) -> float:
    """The share of a's pixels next to b (within the kernel) that lie more than `tolerance`
    farther from the camera than b's pixels there: how much b hides a at their border."""
    if depth is None:
        return 0.0
    near = cv2.dilate(b.astype(np.uint8), kernel).astype(bool) & a
    if not near.any():
        return 0.0
    z = np.where(b & np.isfinite(depth) & (depth > 0), depth, np.inf).astype(np.float32)
    nearest_b = cv2.erode(z, kernel)  # the nearest of b's depths around each pixel
    d = depth[near]
    with np.errstate(invalid="ignore"):
        return float(np.mean(d > nearest_b[near] + tolerance))


def _label_boxes(labels: np.ndarray, n: int) -> list:
    """Bounding boxes (row slice, column slice) of labels 1..n; (None, None) where absent."""
    out = [(None, None)] * n

    objs = find_objects(labels, n)
    for i, sl in enumerate(objs):
        if sl is not None:
            out[i] = sl
    return out


def _filled_hull(mask: np.ndarray) -> np.ndarray:
    """The convex hull of a mask's pixels, filled (the table's region in the image)."""
    v, u = np.nonzero(mask)
    out = np.zeros(mask.shape, np.uint8)
    if len(u) < 3:
        return out > 0
    step = max(1, len(u) // 20000)
    hull = cv2.convexHull(np.stack([u[::step], v[::step]], 1).astype(np.int32))
    cv2.fillConvexPoly(out, hull, 1)
    return out > 0


def _pieces_without_jumps(fg, jumps_h, jumps_v, depth) -> np.ndarray:
    """Connected foreground pieces that no depth jump runs through (int32 labels, 0 = none).

    The farther pixel of each jump is cut out first (the nearer one is the occluder's edge
    and stays), then the cut pixels rejoin the neighbouring piece closest in depth.
    """
    h, w = fg.shape
    cut = np.zeros((h, w), bool)
    if depth is not None and (jumps_h.any() or jumps_v.any()):
        z = np.where(np.isfinite(depth), depth, np.inf)
        far_right = jumps_h & (z[:, 1:] >= z[:, :-1])  # the right pixel is the far one
        cut[:, 1:] |= far_right
        cut[:, :-1] |= jumps_h & ~far_right
        far_down = jumps_v & (z[1:, :] >= z[:-1, :])
        cut[1:, :] |= far_down
        cut[:-1, :] |= jumps_v & ~far_down
    core = fg & ~cut
    _, pieces = cv2.connectedComponents(core.astype(np.uint8), connectivity=4)
    pieces = pieces.astype(np.int32)
    rest = fg & cut
    if rest.any() and depth is not None:
        z = np.where(np.isfinite(depth), depth, 1e3).astype(np.float32)
        for _ in range(3):
            todo = rest & (pieces == 0)
            if not todo.any():
                break
            best = np.zeros((h, w), np.int32)
            best_dz = np.full((h, w), np.inf, np.float32)
            for dv, du in ((0, 1), (0, -1), (1, 0), (-1, 0)):
                lab_n = np.roll(pieces, (dv, du), axis=(0, 1))
                z_n = np.roll(z, (dv, du), axis=(0, 1))
                dz = np.abs(z_n - z)
                better = todo & (lab_n > 0) & (dz < best_dz)
                best[better] = lab_n[better]
                best_dz[better] = dz[better]
            # rejoin only where the step to that neighbour is small (a true rim, not a jump)
            ok = todo & (best > 0) & (best_dz < 0.02)
            if not ok.any():
                break
            pieces[ok] = best[ok]
    return pieces


def _absorb_small_regions(regions: np.ndarray, min_px: int, pieces: np.ndarray) -> np.ndarray:
    """Regions under min_px pixels join the neighbour (in the same piece) they border most."""
    out = regions.copy()
    for _ in range(4):
        counts = np.bincount(out.ravel())
        small = np.flatnonzero((counts > 0) & (counts < min_px))
        small = small[small > 0]
        if len(small) == 0:
            break
        stats = _border_stats(out, same_piece=pieces)
        best: dict[int, tuple[int, int]] = {}
        for (a, b), (pairs,) in stats.items():
            for s, other in ((a, b), (b, a)):
                if counts[s] < min_px and (s not in best or pairs > best[s][1]):
                    # prefer absorbing into the larger of the two when both are small
                    if counts[other] >= counts[s]:
                        best[s] = (other, pairs)
        if not best:
            break
        mapping = np.arange(len(counts))
        for s, (other, _) in best.items():
            mapping[s] = other
        # resolve chains (a -> b -> c)
        for _ in range(8):
            mapping = mapping[mapping]
        out = mapping[out]
    return out


def _border_stats(regions, flag_maps=(), same_piece=None, with_background=False) -> dict:
    """{(a, b): [neighbouring pixel pairs, then per flag map the pairs it flags]} for a < b.

    flag_maps: (horizontal (H, W-1), vertical (H-1, W)) boolean pairs, e.g. depth steps.
    """
    n = int(regions.max()) + 1
    n_flags = len(flag_maps)
    keys_all, flags_all = [], []
    for axis in (1, 0):
        if axis == 1:
            a, b = regions[:, :-1], regions[:, 1:]
            same = None if same_piece is None else same_piece[:, :-1] == same_piece[:, 1:]
        else:
            a, b = regions[:-1, :], regions[1:, :]
            same = None if same_piece is None else same_piece[:-1, :] == same_piece[1:, :]
        sel = a != b
        if not with_background:
            sel &= (a > 0) & (b > 0)
        if same is not None:
            sel &= same
        lo, hi = np.minimum(a[sel], b[sel]), np.maximum(a[sel], b[sel])
        keys_all.append(lo.astype(np.int64) * n + hi)
        flags_all.append(
            np.stack([fm[0 if axis == 1 else 1][sel] for fm in flag_maps], 1).astype(np.int64)
            if n_flags else np.zeros((len(lo), 0), np.int64)
        )
    keys = np.concatenate(keys_all)
    flags = np.concatenate(flags_all)
    if len(keys) == 0:
        return {}
    uniq, inverse = np.unique(keys, return_inverse=True)
    pairs = np.bincount(inverse, minlength=len(uniq))
    sums = [np.bincount(inverse, weights=flags[:, i], minlength=len(uniq)) for i in range(n_flags)]
    return {
        (int(k // n), int(k % n)): [int(pairs[m])] + [int(s[m]) for s in sums]
        for m, k in enumerate(uniq)
    }


def _relabel_by_size(regions: np.ndarray, min_area: int) -> np.ndarray:
    counts = np.bincount(regions.ravel())
    keep = [k for k in np.argsort(-counts) if k > 0 and counts[k] >= min_area]
    mapping = np.zeros(len(counts), np.int32)
    for new, old in enumerate(keep, start=1):
        mapping[old] = new
    return mapping[regions]
