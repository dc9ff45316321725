"""A second people detector: SSDLite-MobileNetV2 on OpenCV's DNN module (ours).

The network is SSD (Liu et al. 2016, "SSD: Single Shot MultiBox Detector") with the SSDLite
heads and MobileNetV2 backbone of Sandler et al. 2018 ("MobileNetV2: Inverted Residuals and
Linear Bottlenecks"), trained for one class, person, and shipped frozen by a PyPI package
(``groupleader.detect.ssd_weights``). It suits cameras close to people, where HOG's 64x128 window
misses tall, cut-off or crowded people.

OpenCV cannot import the whole frozen graph: its pre- and post-processing are TensorFlow loops
(resize by ``map_fn``, anchors, box decoding, NMS). :func:`text_graph` keeps only what feeds the
twelve box-predictor convolutions (six feature maps, box encodings and class logits each) and
makes their input a placeholder; the rest is done here, in numpy: input scaling, the anchors of
TensorFlow's multiple-grid anchor generator (:func:`anchors`), the box decoding (:func:`decode`),
sigmoid scores and IoU non-maximum suppression. Since the anchors follow the feature-map shapes
OpenCV reports, one network serves every input size.
"""

from __future__ import annotations

import math
import re
import tempfile
import threading
from pathlib import Path

import cv2
import numpy as np

from groupleader.core.boxes import iou_matrix
from groupleader.core.types import Detections
from groupleader.detect.params import DetectorParams
from groupleader.detect.people import greedy_suppression

INPUT = "FeatureExtractor/MobilenetV2/MobilenetV2/input"
LAYERS = 6
HEADS = [f"BoxPredictor_{i}/{head}/Conv2D" for i in range(LAYERS) for head in ("BoxEncodingPredictor", "ClassPredictor")]
# The predictor's bias is a BiasAdd after each Conv2D in the graph; OpenCV fuses it into the
# convolution layer, which keeps the Conv2D's name, so that is the output asked for.
_GRAPH_OUTPUTS = [h.replace("/Conv2D", "/BiasAdd") for h in HEADS]


def _node_blocks(text: str):
    """(name, inputs, op, block) of each top-level ``node { ... }`` of a GraphDef in text form."""
    pos = 0
    while (start := text.find("node {", pos)) >= 0:
        depth, i = 0, start
        while True:
            c = text[i]
            depth += c == "{"
            depth -= c == "}"
            if c == "}" and depth == 0:
                break
            i += 1
        block = text[start:i + 1]
        pos = i + 1
        name = re.search(r'^  name: "([^"]+)"', block, re.M).group(1)
        op = re.search(r'^  op: "([^"]+)"', block, re.M).group(1)
        inputs = [s.lstrip("^").split(":")[0] for s in re.findall(r'^  input: "([^"]+)"', block, re.M)]
        yield name, inputs, op, block


def prune(text: str) -> str:
    """The text graph OpenCV can import: the ancestors of the predictor outputs, cut at the
    backbone's input (made a float placeholder); constants are left out, since OpenCV reads
    their values from the binary graph by name and refuses a second definition."""
    nodes = {name: (inputs, op, block) for name, inputs, op, block in _node_blocks(text)}
    missing = [n for n in _GRAPH_OUTPUTS + [INPUT] if n not in nodes]
    if missing:
        raise ValueError(f"not an SSD MobileNetV2 graph: no node {missing[0]}")
    keep, stack = set(), list(_GRAPH_OUTPUTS)
    while stack:
        name = stack.pop()
        if name in keep:
            continue
        keep.add(name)
        if name != INPUT:
            stack.extend(nodes[name][0])
    out = []
    for name, (_inputs, op, block) in nodes.items():
        if name == INPUT:
            out.append(f'node {{\n  name: "{INPUT}"\n  op: "Placeholder"\n  attr {{\n    key: "dtype"\n'
                       '    value {\n      type: DT_FLOAT\n    }\n  }\n}\n')
        elif name in keep and op != "Const":
            out.append(block + "\n")
    return "".join(out)


def text_graph(graph: Path) -> str:
    """:func:`prune` of the graph as OpenCV writes it in text form (weights left out)."""
    with tempfile.TemporaryDirectory() as tmp:
        full = Path(tmp) / "full.pbtxt"
        cv2.dnn.writeTextGraph(str(graph), str(full))
        return prune(full.read_text())


def layer_boxes(params: DetectorParams) -> list[list[tuple[float, float]]]:
    """(scale, aspect ratio) of each anchor of each layer, in the generator's order.

    Scales are spaced evenly from ``ssd_min_scale`` to ``ssd_max_scale`` (Liu et al. 2016, eq. 4);
    every layer has one box per aspect ratio plus one of ratio 1 at the geometric mean of its
    scale and the next (the next of the last is 1); the lowest layer has three: (0.1, 1) and
    its scale at ratios 2 and 1/2 (TensorFlow's ``reduce_boxes_in_lowest_layer``)."""
    lo, hi = params.ssd_min_scale, params.ssd_max_scale
    scales = [lo + (hi - lo) * i / (LAYERS - 1) for i in range(LAYERS)] + [1.0]
    out = []
    for i in range(LAYERS):
        if i == 0:
            out.append([(0.1, 1.0), (scales[0], 2.0), (scales[0], 0.5)])
        else:
            out.append([(scales[i], ar) for ar in params.ssd_aspect_ratios]
                       + [(math.sqrt(scales[i] * scales[i + 1]), 1.0)])
    return out


def anchors(grids: list[tuple[int, int]], size: tuple[int, int], params: DetectorParams) -> np.ndarray:
    """(N, 4) anchors ``cy, cx, h, w`` in input fractions, ordered row, column, anchor per layer.

    grids: (rows, cols) of each feature map. size: input (width, height). An anchor of scale s
    and ratio a is s/sqrt(a) high and s*sqrt(a) wide in units of the input's shorter side, so it
    keeps its shape in pixels on a non-square input; centres sit in the middle of each cell."""
    width, height = size
    short = min(width, height)
    out = []
    for (rows, cols), boxes in zip(grids, layer_boxes(params)):
        s = np.array([b[0] for b in boxes])
        r = np.sqrt([b[1] for b in boxes])
        h, w = s / r * short / height, s * r * short / width
        cy, cx = np.meshgrid((np.arange(rows) + 0.5) / rows, (np.arange(cols) + 0.5) / cols, indexing="ij")
        a = len(boxes)
        out.append(np.column_stack([np.repeat(cy.ravel(), a), np.repeat(cx.ravel(), a),
                                    np.tile(h, rows * cols), np.tile(w, rows * cols)]))
    return np.concatenate(out)


def decode(codes: np.ndarray, anchor: np.ndarray, scales: tuple[float, float, float, float]) -> np.ndarray:
    """SSD box regression (Liu et al. 2016, eq. 2) -> (N, 4) ``ymin, xmin, ymax, xmax`` fractions.

    codes: (N, 4) ``ty, tx, th, tw`` multiplied by ``scales`` at training (10, 10, 5, 5)."""
    t = codes / np.asarray(scales, dtype=float)
    cy = anchor[:, 0] + t[:, 0] * anchor[:, 2]
    cx = anchor[:, 1] + t[:, 1] * anchor[:, 3]
    h = anchor[:, 2] * np.exp(t[:, 2])
    w = anchor[:, 3] * np.exp(t[:, 3])
    return np.column_stack([cy - h / 2, cx - w / 2, cy + h / 2, cx + w / 2])


def to_pixels(corners: np.ndarray, width: int, height: int) -> np.ndarray:
    """Fractions of the (stretched) network input -> ``x, y, w, h`` in pixels of the frame,
    clipped to it (the network saw the whole frame resized, so fractions map to it directly)."""
    c = np.clip(corners, 0.0, 1.0)
    x0, y0, x1, y1 = c[:, 1] * width, c[:, 0] * height, c[:, 3] * width, c[:, 2] * height
    return np.column_stack([x0, y0, x1 - x0, y1 - y0])


def iou_nms(xywh: np.ndarray, scores: np.ndarray, iou: float, limit: int) -> np.ndarray:
    """Greedy NMS by IoU, best score first (ties: lower index); at most ``limit`` indices kept."""
    return greedy_suppression(scores, iou_matrix(xywh, xywh), iou, limit)


def flatten_heads(outputs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int]]]:
    """OpenCV's (1, A*K, rows, cols) head blobs -> box codes (N, 4), class logits (N, C) and the
    grids, rows in the anchors' order (row, column, anchor: TensorFlow's NHWC reshape)."""
    codes, logits, grids = [], [], []
    for box, cls in zip(outputs[0::2], outputs[1::2]):
        rows, cols = box.shape[2:]
        grids.append((rows, cols))
        codes.append(box[0].transpose(1, 2, 0).reshape(-1, 4))
        a = box.shape[1] // 4
        logits.append(cls[0].transpose(1, 2, 0).reshape(rows * cols * a, -1))
    return np.concatenate(codes), np.concatenate(logits), grids


class SSDDetector:
    """People in a frame from the SSDLite person network, behind the HOG detector's interface
    (``detect(image) -> Detections`` in image pixels, best first)."""

    def __init__(self, *, params: DetectorParams = DetectorParams(), graph: Path | None = None):
        from groupleader.detect import ssd_weights

        self.params = params
        graph = graph or ssd_weights.find(params.ssd_weights)
        self._net = cv2.dnn.readNetFromTensorflow(str(graph), _cached_text(graph))
        self._net.setPreferableBackend(cv2.dnn.DNN_BACKEND_OPENCV)
        self._anchors: dict[tuple, np.ndarray] = {}
        # One network holds one input and its outputs: the pipeline's detection threads
        # (``pipeline.hog_threads``) take turns, or they would read each other's results.
        self._lock = threading.Lock()

    def detect(self, image: np.ndarray) -> Detections:
        p = self.params
        height, width = image.shape[:2]
        # The graph scales pixels to [-1, 1] (2x/255 - 1) on RGB; its own resize is bilinear.
        blob = cv2.dnn.blobFromImage(image, 1 / 127.5, tuple(p.ssd_input), (127.5, 127.5, 127.5), swapRB=True)
        with self._lock:
            self._net.setInput(blob)
            outputs = self._net.forward(HEADS)
        codes, logits, grids = flatten_heads(outputs)
        key = (tuple(grids), tuple(p.ssd_input))
        if key not in self._anchors:
            self._anchors[key] = anchors(grids, tuple(p.ssd_input), p)
        return detections_from_heads(codes, logits, self._anchors[key], width, height, p)


def detections_from_heads(codes: np.ndarray, logits: np.ndarray, anchor: np.ndarray, width: int, height: int,
                          params: DetectorParams) -> Detections:
    """Person probability (sigmoid of class 1's logit; 0 is background), the score threshold,
    decoding, NMS; scores leave multiplied by ``ssd_score_scale``."""
    prob = 1.0 / (1.0 + np.exp(-logits[:, 1].astype(float)))
    keep = np.flatnonzero(prob >= params.ssd_score)
    xywh = to_pixels(decode(codes[keep].astype(float), anchor[keep], params.ssd_box_scales), width, height)
    kept = iou_nms(xywh, prob[keep], params.ssd_nms_iou, params.ssd_max_boxes)
    return Detections(xywh[kept].reshape(-1, 4), prob[keep][kept] * params.ssd_score_scale)


_TEXT: dict[str, str] = {}


def _cached_text(graph: Path) -> str:
    """Path of the pruned text graph for ``graph``, made once per process in a temp folder."""
    key = str(Path(graph).resolve())
    if key not in _TEXT:
        folder = Path(tempfile.mkdtemp(prefix="groupleader-ssd-"))
        path = folder / "ssd.pbtxt"
        path.write_text(text_graph(Path(graph)))
        _TEXT[key] = str(path)
    return _TEXT[key]
