"""A classical colour-key instance segmenter for the synthetic benchmark's images.

The benchmark paints every object category and every person slot's clothing with one
saturated palette hue, skin with an orange hue at low saturation, and keeps background and
ground below ``BACKGROUND_MAX_SATURATION`` (``recon.categories``); distractors (objects of
other categories) sit at a saturation between the two, at hues away from skin, so they key
to nothing but count as foreground. Lambert shading under
white light scales brightness but keeps hue and saturation, so pixels are classified in HSV:

1. a pixel bright enough and saturated like the palette takes the nearest palette hue
   (if within ``hue_tolerance``); one moderately saturated near the skin hue is skin;
2. each key's pixel mask is cleaned by a morphological opening (removes anti-aliased seams
   where two colours blend into a third hue) and closing (fills noise holes);
3. connected components of one key are grouped into instances by proximity, not by
   connectivity alone: two components merge when they (nearly) touch, or when the gap
   between their closest points is short relative to their sizes and mostly covered by
   other foreground (an occluder cut the instance in two). Far-apart components with
   background between them stay separate instances;
4. skin components join the person whose clothing they touch (split by nearest clothing
   pixel when they touch several), else the nearest person within ``skin_max_distance``.

The score of an instance is the fraction of its key pixels whose hue and saturation are
close to the key colour. Nothing here reads ground truth.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from recon.categories import (
    BACKGROUND_MAX_SATURATION,
    CATEGORIES,
    OBJECT_CATEGORIES,
    PALETTE_SATURATION,
    PERSON,
    PERSON_HUES,
    SKIN_HSV,
)
from recon.perception.detection import Detection, check_rgb_image
from recon.perception.grouping import group_components
from recon.scene import mask_bbox

log = logging.getLogger(__name__)

# Key codes: 0..7 object categories (OBJECT_CATEGORIES order), then person slots.
KEY_HUES = np.array([CATEGORIES[c].hue for c in OBJECT_CATEGORIES] + list(PERSON_HUES))
KEY_CATEGORIES: tuple[str, ...] = (*OBJECT_CATEGORIES, *([PERSON] * len(PERSON_HUES)))
NO_KEY = -1


@dataclass(frozen=True)
class ColourKeySettings:
    """Thresholds of the colour-key segmenter (hues in degrees, saturation/value in [0, 1])."""

    min_value: float = 0.12  # darker pixels are left unclassified
    palette_min_saturation: float = 0.5  # above skin (0.35), below the palette (0.85)
    hue_tolerance: float = 12.0  # palette hues are 30 degrees apart
    skin_hue_tolerance: float = 12.0
    skin_min_saturation: float = 0.26
    skin_max_saturation: float = 0.55
    foreground_min_saturation: float = BACKGROUND_MAX_SATURATION + 0.03
    open_radius: int = 1
    close_radius: int = 2
    min_area: int = 40  # pixels; components smaller than this (a quarter for skin) are dropped
    merge_touch_px: float = 3.0  # components this close always merge
    merge_gap_factor: float = 1.5  # max gap, relative to the two components' summed extents
    merge_min_foreground: float = 0.7  # fraction of the gap that must be non-background
    skin_bridge_px: int = 2  # skin within this many pixels of clothing touches it
    skin_max_distance: float = 12.0  # detached skin further from every person is dropped
    score_hue_tolerance: float = 6.0
    score_saturation_tolerance: float = 0.15
    denoise: int = 3  # median filter aperture applied before classifying (0 or 1: none)


def _hue_distance(hue: np.ndarray, ref: np.ndarray | float) -> np.ndarray:
    d = np.abs(hue - ref) % 360.0
    return np.minimum(d, 360.0 - d)


HUE_BINS = 1440  # quarter-degree lookup of the nearest palette hue


def _nearest_key_table() -> tuple[np.ndarray, np.ndarray]:
    """(HUE_BINS,) nearest key index and its hue distance for each quarter-degree hue."""
    centres = (np.arange(HUE_BINS) + 0.5) * (360.0 / HUE_BINS)
    dist = _hue_distance(centres[:, None], KEY_HUES)
    key = np.argmin(dist, axis=1)
    return key, dist[np.arange(HUE_BINS), key]


def _window(mask: np.ndarray, margin: int) -> tuple[slice, slice]:
    """Bounding slices of a non-empty mask grown by ``margin`` pixels, clipped."""
    ys, xs = np.nonzero(mask)
    h, w = mask.shape
    return (slice(max(ys.min() - margin, 0), min(ys.max() + 1 + margin, h)),
            slice(max(xs.min() - margin, 0), min(xs.max() + 1 + margin, w)))


def _disc(radius: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


class ColourKeySegmenter:
    """`Detector` for palette-painted images (see the module docstring)."""

    def __init__(self, settings: ColourKeySettings | None = None):
        self.settings = settings or ColourKeySettings()
        self._table = _nearest_key_table()

    def classify(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-pixel classes of an (H, W, 3) uint8 RGB image.

        Returns (key (H, W) int, the palette key index or NO_KEY; skin (H, W) bool;
        foreground (H, W) bool, anything more saturated than the background).
        """
        s = self.settings
        if s.denoise > 1:
            image = cv2.medianBlur(np.ascontiguousarray(image), s.denoise)
        hsv = cv2.cvtColor(image.astype(np.float32) / 255.0, cv2.COLOR_RGB2HSV)
        hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2]
        bright = val >= s.min_value
        table_key, table_dist = self._table
        bins = np.minimum((hue * (HUE_BINS / 360.0)).astype(np.int32), HUE_BINS - 1)
        ok = bright & (sat >= s.palette_min_saturation) & (table_dist[bins] <= s.hue_tolerance)
        key = np.where(ok, table_key[bins], NO_KEY)
        skin = bright & (sat >= s.skin_min_saturation) & (sat <= s.skin_max_saturation) & \
            (_hue_distance(hue, SKIN_HSV[0]) <= s.skin_hue_tolerance)
        foreground = bright & (sat >= s.foreground_min_saturation)
        return key, skin, foreground

    def _clean(self, mask: np.ndarray) -> np.ndarray:
        s = self.settings
        m = mask.astype(np.uint8)
        if s.open_radius > 0:
            m = cv2.morphologyEx(m, cv2.MORPH_OPEN, _disc(s.open_radius))
        if s.close_radius > 0:
            m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, _disc(s.close_radius))
        return m.astype(bool)

    def _close(self, mask: np.ndarray) -> np.ndarray:
        radius = self.settings.close_radius
        if radius <= 0:
            return mask
        return cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, _disc(radius)) > 0

    def _components(self, mask: np.ndarray, min_area: int) -> list[np.ndarray]:
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), 8)
        return [labels == i for i in range(1, count) if stats[i, cv2.CC_STAT_AREA] >= min_area]

    def _score(self, hsv_hue: np.ndarray, sat: np.ndarray, mask: np.ndarray,
               key_hue: float) -> float:
        s = self.settings
        close = (_hue_distance(hsv_hue[mask], key_hue) <= s.score_hue_tolerance) & \
            (np.abs(sat[mask] - PALETTE_SATURATION) <= s.score_saturation_tolerance)
        return float(close.mean()) if close.size else 0.0

    def detect(self, image: np.ndarray) -> list[Detection]:
        """Instances of an (H, W, 3) uint8 RGB image: people first (by clothing key), then
        objects in ``OBJECT_CATEGORIES`` order, each group left to right."""
        s = self.settings
        check_rgb_image(image)
        key, skin, foreground = self.classify(image)
        hsv = cv2.cvtColor(image.astype(np.float32) / 255.0, cv2.COLOR_RGB2HSV)
        found: list[tuple[int, np.ndarray]] = []  # (key index, instance key-pixel mask)
        for k in range(len(KEY_HUES)):
            if not (key == k).any():
                continue
            parts = self._components(self._clean(key == k), s.min_area)
            for group in group_components(parts, foreground, s.merge_touch_px,
                                          s.merge_gap_factor, s.merge_min_foreground):
                found.append((k, group))
        people = [(k, m) for k, m in found if KEY_CATEGORIES[k] == PERSON]
        person_masks = self._attach_skin([m for _, m in people], self._clean(skin))
        detections: list[Detection] = []
        for (k, key_mask), full in zip(people, person_masks, strict=True):
            # Closing fills the anti-aliased seams between clothing and skin.
            detections.append(self._detection(k, key_mask, self._close(full), hsv))
        for k, key_mask in found:
            if KEY_CATEGORIES[k] != PERSON:
                detections.append(self._detection(k, key_mask, key_mask, hsv))
        order = {c: i for i, c in enumerate((PERSON, *OBJECT_CATEGORIES))}
        detections.sort(key=lambda d: (order[d.category], d.bbox[0], d.bbox[1]))
        log.debug("colour key: %d instances in a %dx%d image", len(detections),
                  image.shape[1], image.shape[0])
        return detections

    def _detection(self, k: int, key_mask: np.ndarray, mask: np.ndarray,
                   hsv: np.ndarray) -> Detection:
        score = self._score(hsv[..., 0], hsv[..., 1], key_mask, float(KEY_HUES[k]))
        box = mask_bbox(mask)
        assert box is not None  # components are non-empty
        return Detection(KEY_CATEGORIES[k], score, box, mask)

    def _attach_skin(self, clothing: list[np.ndarray], skin: np.ndarray) -> list[np.ndarray]:
        """Each person's clothing mask plus the skin pixels assigned to that person."""
        s = self.settings
        people = [m.copy() for m in clothing]
        if not people or not skin.any():
            return people
        labels = np.zeros(skin.shape, dtype=np.int32)  # 1-based person label per clothing px
        for i, m in enumerate(clothing):
            labels[m & (labels == 0)] = i + 1
        for part in self._components(skin, max(s.min_area // 4, 1)):
            ring = cv2.dilate(part.astype(np.uint8), _disc(s.skin_bridge_px)).astype(bool)
            touching = np.unique(labels[ring & (labels > 0)])
            if len(touching) == 1:
                people[touching[0] - 1] |= part
            elif len(touching) > 1:
                self._split_skin(part, touching, labels, people)
            else:
                owner = self._nearest_person(part, labels)
                if owner is None:
                    log.debug("skin component of %d px far from every person dropped",
                              part.sum())
                else:
                    people[owner] |= part
        return people

    def _nearest_person(self, part: np.ndarray, labels: np.ndarray) -> int | None:
        """Index of the person with clothing nearest to ``part`` (within
        ``skin_max_distance``), else None."""
        window = _window(part, int(np.ceil(self.settings.skin_max_distance)) + 1)
        crop = labels[window]
        if not crop.any():
            return None
        dist, (iy, ix) = ndimage.distance_transform_edt(crop == 0, return_indices=True)
        ys, xs = np.nonzero(part[window])
        k = int(np.argmin(dist[ys, xs]))
        if dist[ys[k], xs[k]] > self.settings.skin_max_distance:
            return None
        return int(crop[iy[ys[k], xs[k]], ix[ys[k], xs[k]]]) - 1

    def _split_skin(self, part: np.ndarray, touching: np.ndarray, labels: np.ndarray,
                    people: list[np.ndarray]) -> None:
        """Assign each pixel of a skin component touching several people to the nearest
        clothing pixel among those people. The search window (the component's box grown by
        its extent plus the contact distance) holds every such nearest pixel."""
        ys, xs = np.nonzero(part)
        extent = int(max(ys.max() - ys.min(), xs.max() - xs.min())) + 1
        window = _window(part, extent + self.settings.skin_bridge_px + 1)
        crop = labels[window]
        only = np.where(np.isin(crop, touching), crop, 0)
        _, (iy, ix) = ndimage.distance_transform_edt(only == 0, return_indices=True)
        owner = np.zeros(labels.shape, dtype=np.int32)
        owner[window] = only[iy, ix]
        for label in touching:
            people[label - 1] |= part & (owner == label)
