"""The semantic scene completion network: ScanComplete's coarse-to-fine hierarchy of
autoregressive voxel groups, unrolled as in the paper's section 3.2 (Figure 6).

Per level: the scan's features are computed once and shared by the 8 group subnetworks; each
group's prediction is turned into features once and handed to every later group; the groups are
assembled only at the end. `naive=True` runs the original schedule instead (previous groups'
features recomputed for every group, the full grid reassembled after every group) with the same
weights and the same outputs, so the speed-up can be measured.
"""

from dataclasses import asdict, dataclass

import torch
from torch import nn

from .groups import GROUPS, assemble, pad_to_even, space_to_groups, split

INPUT_CHANNELS = 2  # FTDF and surface channel (paper Eq. 1 and 3)


@dataclass
class ModelConfig:
    levels: int = 3  # coarse to fine (paper: 19, 9, 5 cm)
    classes: int = 9  # the class table, 0 = empty
    scan_channels: int = 32  # per-level scan encoder output width (4c of its blocks; paper Figure 5: 32 and 64)
    scan_blocks: int = 3  # the scan encoder is shared by all 8 groups, so capacity goes here
    group_channels: int = 8  # c of the group subnetwork's blocks (4c out)
    prediction_channels: int = 8  # features of one group's prediction
    blocks_per_group: int = 1
    d_max: float = 3.0  # TDF truncation, voxels

    def to_dict(self) -> dict:
        return asdict(self)


class Block(nn.Module):
    """ScanComplete's building block: 1x1x1 conv, 3x3x3 conv, 1x1x1 conv to 4c channels, with a
    1x1x1 shortcut when the channel counts differ."""

    def __init__(self, inputs: int, channels: int):
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv3d(inputs, channels, 1), nn.ReLU(inplace=True),
            nn.Conv3d(channels, channels, 3, padding=1), nn.ReLU(inplace=True),
            nn.Conv3d(channels, 4 * channels, 1),
        )
        self.shortcut = nn.Identity() if inputs == 4 * channels else nn.Conv3d(inputs, 4 * channels, 1)

    def forward(self, x):
        return torch.relu(self.body(x) + self.shortcut(x))


class GroupNetwork(nn.Module):
    """Predicts one group: blocks, then a TDF head and a class head."""

    def __init__(self, inputs: int, config: ModelConfig):
        super().__init__()
        width = 4 * config.group_channels
        layers = [Block(inputs, config.group_channels)]
        layers += [Block(width, config.group_channels) for _ in range(config.blocks_per_group - 1)]
        self.blocks = nn.Sequential(*layers)
        self.tdf = nn.Conv3d(width, 1, 1)
        self.classes = nn.Conv3d(width, config.classes, 1)

    def forward(self, x):
        features = self.blocks(x)
        return self.tdf(features), self.classes(features)


class Level(nn.Module):
    """One hierarchy level: scan encoder, per-group prediction encoders and 8 group networks."""

    def __init__(self, config: ModelConfig, has_coarser: bool):
        super().__init__()
        self.config = config
        prediction_inputs = 1 + config.classes  # TDF and class probabilities
        self.scan = nn.Sequential(Block(GROUPS * INPUT_CHANNELS, config.scan_channels // 4),
                                  *[Block(config.scan_channels, config.scan_channels // 4) for _ in range(config.scan_blocks - 1)])
        self.coarser = Block(GROUPS * prediction_inputs, config.scan_channels // 4) if has_coarser else None
        self.predictions = nn.ModuleList(nn.Conv3d(prediction_inputs, config.prediction_channels, 1) for _ in range(GROUPS))
        context = config.scan_channels * (2 if has_coarser else 1)
        self.groups = nn.ModuleList(GroupNetwork(context + g * config.prediction_channels, config) for g in range(GROUPS))

    def forward(self, scan, coarser=None, teacher=None, naive=False):
        """scan : (n, 2, x, y, z) at this level (even sizes); coarser : (n, 1 + classes, x, y, z)
        the coarser level's prediction upsampled here; teacher : optional (n, 1 + classes, x, y, z)
        ground truth fed to later groups instead of predictions (teacher forcing).
        Returns TDF (n, 1, x, y, z) and class logits (n, classes, x, y, z)."""
        truth = split(teacher) if teacher is not None else None
        if naive:
            return self._naive(scan, coarser, truth)
        context = self._context(scan, coarser)  # once, shared by all 8 groups
        previous, tdfs, logits = [], [], []
        for g, network in enumerate(self.groups):
            tdf, classes = network(torch.cat([context, *previous], dim=1))
            tdfs.append(tdf)
            logits.append(classes)
            shown = truth[g] if truth is not None else self._as_prediction(tdf, classes)
            previous.append(self.predictions[g](shown))  # computed once, reused by every later group
        return assemble(tdfs), assemble(logits)

    def _context(self, scan, coarser):
        context = [self.scan(space_to_groups(scan))]
        if self.coarser is not None:
            context.append(self.coarser(space_to_groups(coarser)))
        return torch.cat(context, dim=1)

    def _naive(self, scan, coarser, truth):
        """The original schedule: every group encodes the scan again and recomputes its
        predecessors' features from the full grid, which is reassembled after every group."""
        n, _, x, y, z = scan.shape
        x, y, z = x // 2, y // 2, z // 2
        grid = scan.new_zeros((n, 1 + self.config.classes, 2 * x, 2 * y, 2 * z))
        tdf_grid = scan.new_zeros((n, 1, 2 * x, 2 * y, 2 * z))
        logit_grid = scan.new_zeros((n, self.config.classes, 2 * x, 2 * y, 2 * z))
        for g, network in enumerate(self.groups):
            context = self._context(scan, coarser)
            parts = split(grid)
            previous = [self.predictions[p](parts[p]) for p in range(g)]
            tdf, classes = network(torch.cat([context, *previous], dim=1))
            shown = truth[g] if truth is not None else self._as_prediction(tdf, classes)
            tdf_parts, logit_parts, shown_parts = split(tdf_grid), split(logit_grid), split(grid)
            tdf_parts[g], logit_parts[g], shown_parts[g] = tdf, classes, shown
            tdf_grid, logit_grid, grid = assemble(tdf_parts), assemble(logit_parts), assemble(shown_parts)
        return tdf_grid, logit_grid

    def _as_prediction(self, tdf, classes):
        return torch.cat([tdf, torch.softmax(classes, dim=1)], dim=1)


class CompletionNetwork(nn.Module):
    """The hierarchy: level l is conditioned on level l - 1's prediction, upsampled 2x."""

    def __init__(self, config: ModelConfig | None = None):
        super().__init__()
        self.config = config = config or ModelConfig()
        self.levels = nn.ModuleList(Level(config, has_coarser=level > 0) for level in range(config.levels))

    def forward(self, scans: list[torch.Tensor], teachers=None, naive=False):
        """scans : per level (n, 2, x_l, y_l, z_l), each level twice the previous one's size.
        Returns per level (tdf, class logits), cropped back to each scan's size."""
        outputs, coarser = [], None
        for level, (network, scan) in enumerate(zip(self.levels, scans)):
            size = scan.shape[-3:]
            padded = pad_to_even(scan)
            upsampled = None
            if coarser is not None:
                upsampled = torch.repeat_interleave(torch.repeat_interleave(torch.repeat_interleave(coarser, 2, 2), 2, 3), 2, 4)
                upsampled = pad_to_even(upsampled[..., :size[0], :size[1], :size[2]])
            teacher = pad_to_even(teachers[level]) if teachers is not None else None
            tdf, logits = network(padded, upsampled, teacher, naive)
            tdf, logits = tdf[..., :size[0], :size[1], :size[2]], logits[..., :size[0], :size[1], :size[2]]
            outputs.append((tdf, logits))
            coarser = torch.cat([tdf, torch.softmax(logits, dim=1)], dim=1)  # trained end to end through all levels
        return outputs
