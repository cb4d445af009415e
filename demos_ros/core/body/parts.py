"""Body-part vertex sets for the paper's anchors (feet, heels, toes, gluteus, back, hands).

DEMOS annotates states from which body parts touch the scene without moving
(paper section 3.1): both feet = idle, one foot = locomotion, gluteus (and not
back) = sitting, back = lying.  This module gives, for a loaded body model,
the vertex ids of those parts:

    part_vertex_ids(model) -> {'left_foot', 'right_foot', 'left_heel', 'left_toe',
                               'right_heel', 'right_toe', 'gluteus', 'back',
                               'left_hand', 'right_hand'} -> sorted int64 ids

The table belongs to one model: whoever holds the model (a generator, an
entry point that loaded ``config/body_model.yaml``) builds it and passes it on.

Which table applies to which model
----------------------------------
* **Real SMPL-X files** (10 475 vertices, SMPL-X topology): the coarse body
  segments come from :data:`SMPLX_SEGMENTS`, the public SMPL-X vertex
  segmentation published by Meshcapade (``smplx_vert_segmentation.json``,
  https://meshcapade.wiki/SMPL#mesh-templates--samples) as range-encoded in
  open-mmlab/mmhuman3d, ``mmhuman3d/core/conventions/segmentation/smplx.py``
  (commit 8c95747, Apache-2.0).  Only the segments the anchors need are
  recorded here; they are facts about the SMPL-X mesh topology.
* **The procedural stand-in** (:mod:`demos_ros.core.body.standin`): the same
  segment names are filled by construction from the stand-in's own parts
  (foot, toes, pelvis, spine tubes, palm, fingers), read from the model file.

Both then go through the same rules (:func:`anchor_parts`), evaluated on the
model's own rest template in SMPL-X's frame (y up, +z forward, +x left):

* ``<side>_foot`` = segments ``<side>Foot`` + ``<side>ToeBase``;
* ``<side>_heel`` = foot vertices behind the ankle joint (z < z_ankle);
* ``<side>_toe``  = segment ``<side>ToeBase``;
* ``gluteus``     = segment ``hips`` behind and below the pelvis joint;
* ``back``        = segments ``spine``, ``spine1``, ``spine2`` behind the spine
  joints (posterior half of the trunk);
* ``<side>_hand`` = segments ``<side>Hand`` + ``<side>HandIndex1`` (palm and
  fingers).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from . import joints as J

#: Anchor part names, in a fixed order.
PART_NAMES = ("left_foot", "right_foot", "left_heel", "left_toe", "right_heel",
              "right_toe", "gluteus", "back", "left_hand", "right_hand")

#: SMPL-X vertex segments (subset of Meshcapade's segmentation, see the module
#: docstring for the source), as space-separated inclusive ranges "a-b" or ids.
SMPLX_SEGMENTS_RANGES: dict[str, str] = {
    "leftFoot": (
        "5881-5919 5922-5930 5933 8728-8730 8839-8925 8929-8930 8934-8935 "
    ),
    "leftToeBase": (
        "5765-5872 5890 5893 5895 5897 5899 5901 5903-5904 5906 5908 5911-5912 5914 5916 "
    ),
    "rightFoot": (
        "8575-8717 "
    ),
    "rightToeBase": (
        "8459-8566 8584 8587 8589 8591 8593 8595 8597-8598 8600 8602 8605-8606 8608 8610 "
    ),
    "hips": (
        "3262-3263 3284-3285 3292-3293 3306-3309 3335 3350 3428-3429 3432-3434 3439-3442 "
        "3447-3448 3454-3455 3460-3476 3485-3500 3510-3520 3542-3543 3546-3550 3562 3567-3569 "
        "3734-3736 3798-3799 3804 3839-3843 3879 3884-3885 3889-3890 3902-3903 3916-3917 3958 "
        "3969-3972 3986 3993-3994 4002 4041 4065-4066 4080-4084 4088 4130 4144-4145 4147 "
        "4165-4166 4291-4292 4297-4298 4320-4321 4401-4425 5490-5494 5497-5498 5502-5517 5520 "
        "5557 5574-5575 5596 5600-5601 5603-5604 5613-5615 5620 5622 5630-5631 5658-5699 "
        "5703-5705 5711-5727 5931 5934 5939 5941-5942 5946 5949 6025-6026 6047-6048 6055-6056 "
        "6069-6072 6098 6113 6189-6190 6193-6195 6200-6203 6208-6209 6215-6216 6221-6237 "
        "6246-6261 6271-6281 6303-6304 6307-6311 6323 6328-6330 6556-6557 6594-6598 6634-6635 "
        "6650-6651 6664-6665 6706 6717-6720 6734 6741-6742 6824-6828 6832 6874 6888-6889 6891 "
        "6909-6910 7137-7161 8219-8240 8324-8325 8352-8393 8397-8399 8405-8421 "
    ),
    "spine": (
        "3244-3245 3260-3263 3284-3287 3292-3295 3350-3351 3397-3400 3428-3431 3519-3520 "
        "3546-3547 3549-3556 3822-3823 3844-3845 3851-3852 3886-3888 3891 3904-3907 3960-3963 "
        "3965-3968 3970 3977-3978 4114-4129 4400 5401-5423 5425-5426 5429 5488-5489 5495-5496 "
        "5623 5629-5631 5699 5939-5941 5943 5948 5950 6007-6008 6023-6026 6047-6050 6055-6058 "
        "6113-6114 6158-6161 6189-6192 6280-6281 6307-6308 6310-6317 6579-6580 6599-6600 "
        "6636-6639 6652-6655 6708-6711 6713-6716 6718 6725-6726 6858-6873 7136 8135-8157 "
        "8159-8160 8163 8323-8325 8393 8722-8724 8726 9022-9024 9026 "
    ),
    "spine1": (
        "3228-3231 3240-3251 3272-3273 3276-3277 3282-3283 3288-3291 3298-3301 3314-3322 3352 "
        "3355-3357 3369 3383-3384 3393-3394 3399-3400 3426-3427 3521-3524 3555-3559 3570-3573 "
        "3824-3830 3833 3836-3838 3844 3855-3856 3873 3892-3893 3896-3897 3908-3910 3981-3982 "
        "3985 4052-4054 4056-4058 4069-4070 4392-4394 5417-5429 5448-5449 5459 5483 5485-5486 "
        "5489 5531-5532 5534 5632 5634-5635 5638-5639 5642 5644-5648 5944 5950 5991-5994 "
        "6003-6014 6035-6036 6039-6040 6045-6046 6051-6054 6061-6064 6077-6085 6115-6118 6130 "
        "6144-6145 6154-6155 6160-6161 6187-6188 6282-6285 6316-6320 6331-6334 6581-6588 "
        "6591-6593 6599 6624 6640-6641 6644-6645 6656-6658 6729-6730 6733 6798-6800 6802-6804 "
        "6813-6814 7128-7130 8151-8163 8182-8183 8193 8217-8218 8326 8328-8329 8332-8333 8336 "
        "8338-8342 8726 9026 "
    ),
    "spine2": (
        "3210-3211 3214-3227 3232-3239 3252-3255 3268-3271 3274-3275 3278-3281 3296-3297 "
        "3302-3305 3310-3313 3323-3334 3342-3343 3345-3347 3358-3365 3367-3368 3370-3382 "
        "3385-3392 3395-3396 3435-3438 3443-3446 3449-3453 3525-3526 3560-3561 3831-3832 "
        "3834-3835 3846-3850 3853-3854 3857 3872 3874 3894-3895 3911-3913 3922-3946 3979-3980 "
        "3983-3984 4032 4049-4051 4055 4059 4068 4071 4136-4137 4168-4169 4174-4175 4279-4280 "
        "4391 4395-4399 4426-4429 4434-4438 4452-4457 4486 4497-4498 5349-5350 5395-5396 "
        "5430-5447 5450 5453-5454 5457-5458 5460-5462 5480-5482 5484 5487 5499-5501 5519 "
        "5521-5526 5528-5530 5533 5536 5547-5556 5558-5571 5598-5599 5611-5612 5618-5619 5621 "
        "5633 5636-5637 5640-5641 5643 5650-5657 5920-5921 5932 5935-5938 5945 5947 5973-5974 "
        "5977-5990 5995-6002 6015-6018 6031-6034 6037-6038 6041-6044 6059-6060 6065-6068 "
        "6073-6076 6086-6097 6105-6106 6108-6110 6119-6126 6128-6129 6131-6143 6146-6153 "
        "6156-6157 6196-6199 6204-6207 6210-6214 6286-6287 6321-6322 6589-6590 6601-6608 6623 "
        "6625 6642-6643 6659-6661 6670-6694 6727-6728 6731-6732 6779 6795-6797 6801 6805 6812 "
        "6815 6880-6881 6912-6913 6918-6919 7127 7131-7135 7162-7165 7170-7174 7188-7193 7222 "
        "7233-7234 8129-8130 8164-8181 8184 8187-8188 8191-8192 8194-8196 8214-8216 8241-8247 "
        "8249 8260-8283 8307-8308 8316-8317 8327 8330-8331 8334-8335 8337 8344-8351 8727 9027 "
    ),
    "leftHand": (
        "4595-4640 4645-4650 4655-4680 4683-4715 4720 4723 4727-4736 4743-4758 4763-4765 "
        "4768-4769 4776-4778 4784-4794 4796-4799 4803-4817 4820 4822 4824-4828 4835-4843 4845 "
        "4849-4854 4860-4874 4876-4885 4888-4893 4898-4899 4901-4904 4907 5211-5212 5221-5222 "
        "5311-5348 5351-5394 "
    ),
    "leftHandIndex1": (
        "4641-4644 4651-4654 4669 4681-4682 4737-4745 4759-4760 4766-4768 4770-4783 4791-4793 "
        "4795 4800-4802 4805 4818-4819 4829-4834 4846-4847 4859-4861 4872 4874-4877 4883-4884 "
        "4886-4888 4890-4891 4894-4897 4905-5210 5213-5220 5223-5310 "
    ),
    "rightHand": (
        "7331-7376 7381-7386 7391-7416 7419-7451 7456 7459 7463-7472 7479-7494 7499-7501 "
        "7504-7505 7512-7514 7520-7530 7532-7535 7539-7553 7556 7558 7560-7564 7571-7579 7581 "
        "7585-7590 7596-7610 7612-7621 7624-7629 7634-7635 7637-7640 7643 7947-7948 7957-7958 "
        "8047-8128 "
    ),
    "rightHandIndex1": (
        "7377-7380 7387-7390 7405 7417-7418 7473-7481 7495-7496 7502-7504 7506-7519 7527-7529 "
        "7531 7536-7538 7541 7554-7555 7565-7570 7582-7583 7595-7597 7608 7610-7613 7619-7620 "
        "7622-7624 7626-7627 7630-7633 7641-7946 7949-7956 7959-8046 "
    ),
}

#: Which stand-in parts (``standin_part_names`` without the side prefix) fill
#: each segment name.
STANDIN_SEGMENT_PARTS: dict[str, tuple[str, ...]] = {
    "leftFoot": ("L_foot",), "rightFoot": ("R_foot",),
    "leftToeBase": ("L_toes",), "rightToeBase": ("R_toes",),
    "hips": ("C_pelvis",),
    "spine": ("C_abdomen",), "spine1": ("C_lower_chest",), "spine2": ("C_chest",),
    "leftHand": ("L_palm",), "rightHand": ("R_palm",),
    "leftHandIndex1": tuple(f"L_{f}{k}" for f in J.FINGER_NAMES for k in (1, 2, 3)),
    "rightHandIndex1": tuple(f"R_{f}{k}" for f in J.FINGER_NAMES for k in (1, 2, 3)),
}


#: Margin (m) of the geometric splits, so that mirror-image vertices fall on the same side.
EPS = 1e-4


class PartTableError(ValueError):
    """No part table fits the model (unknown topology)."""


def decode_ranges(text: str) -> np.ndarray:
    """"1-3 7 9-10" -> array([1, 2, 3, 7, 9, 10]) (sorted, unique, int64)."""
    out: list[int] = []
    for tok in text.split():
        a, _, b = tok.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return np.unique(np.asarray(out, dtype=np.int64))


def smplx_segments() -> dict[str, np.ndarray]:
    """The recorded SMPL-X segments as id arrays."""
    return {k: decode_ranges(v) for k, v in SMPLX_SEGMENTS_RANGES.items()}


def standin_segments(part_of_vertex: np.ndarray, part_names) -> dict[str, np.ndarray]:
    """Segments of the stand-in from its per-vertex part labels."""
    names = [str(n) for n in part_names]
    out = {}
    for seg, parts in STANDIN_SEGMENT_PARTS.items():
        codes = [names.index(p) for p in parts]
        out[seg] = np.nonzero(np.isin(part_of_vertex, codes))[0].astype(np.int64)
    return out


def anchor_parts(segments: dict[str, np.ndarray], v_template: np.ndarray,
                 rest_joints: np.ndarray) -> dict[str, np.ndarray]:
    """Apply the anchor rules (module docstring) to segments of one model.

    ``v_template (V, 3)`` and ``rest_joints (55, 3)`` in SMPL-X's frame.
    """
    z, y = v_template[:, 2], v_template[:, 1]
    out: dict[str, np.ndarray] = {}
    for side, seg in (("left", "left"), ("right", "right")):
        foot = np.union1d(segments[f"{seg}Foot"], segments[f"{seg}ToeBase"])
        ankle = rest_joints[J.JOINT_INDEX[f"{side}_ankle"]]
        out[f"{side}_foot"] = foot
        out[f"{side}_heel"] = foot[z[foot] < ankle[2] - EPS]
        out[f"{side}_toe"] = segments[f"{seg}ToeBase"]
        out[f"{side}_hand"] = np.union1d(segments[f"{seg}Hand"], segments[f"{seg}HandIndex1"])
    pelvis = rest_joints[J.ROOT]
    hips = segments["hips"]
    out["gluteus"] = hips[(z[hips] < pelvis[2] - EPS) & (y[hips] < pelvis[1] - EPS)]
    trunk = np.unique(np.concatenate([segments["spine"], segments["spine1"], segments["spine2"]]))
    spine_z = rest_joints[[J.JOINT_INDEX[n] for n in ("spine1", "spine2", "spine3")], 2].mean()
    out["back"] = trunk[z[trunk] < spine_z - EPS]
    return {k: np.asarray(out[k], dtype=np.int64) for k in PART_NAMES}


@lru_cache(maxsize=8)
def _parts_for_file(model_file: str, v_bytes: bytes, j_bytes: bytes, is_standin: bool):
    v = np.frombuffer(v_bytes, dtype=np.float64).reshape(-1, 3)
    j = np.frombuffer(j_bytes, dtype=np.float64).reshape(-1, 3)
    if is_standin:
        with np.load(model_file, allow_pickle=False) as data:
            segments = standin_segments(data["standin_part_of_vertex"], data["standin_part_names"])
    else:
        if len(v) != 10475:
            raise PartTableError(
                f"{model_file} has {len(v)} vertices; the recorded part table is for the "
                "SMPL-X topology (10475 vertices)")
        segments = smplx_segments()
    return anchor_parts(segments, v, j)


def part_vertex_ids(model) -> dict[str, np.ndarray]:
    """Anchor part vertex ids for a :class:`~demos_ros.core.body.model.BodyModel`.

    Picks the stand-in's own table when ``model.is_standin``, the SMPL-X
    table otherwise (see the module docstring).  Returns fresh copies.
    """
    v, j = model.rest_template()
    parts = _parts_for_file(str(model.model_file), np.asarray(v, np.float64).tobytes(),
                            np.asarray(j, np.float64).tobytes(), bool(model.is_standin))
    return {k: a.copy() for k, a in parts.items()}

