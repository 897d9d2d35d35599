"""Motion data of the boxer: import (BVH, DeepMimic), retargeting, clips, datasets, reports."""
