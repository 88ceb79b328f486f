"""The paper's published figures (Di Palo & Johns, RA-L 2024; ../shared/paper), beside which
every experiment reports its own. Only numbers printed in the paper's text and tables are here:
Fig. 4, Fig. 5 and the baselines' bars of Fig. 6 are plots whose values the text does not give,
so the reports state the paper's ranking for them instead of inventing values."""

# Sec. IV-B, Fig. 6: the method's success by split (1 demonstration per training object)
RAR_BY_SPLIT = {"train": 0.80, "intra": 0.73, "inter": 0.67}

# Table I: success on an unseen object of each task's class, alignment done (no retrieval)
TABLE_I_TASKS = ("grasp_can", "grasp_mug", "unscrew_bottle", "pour", "close_bottle", "insert_bread")
TABLE_I = {
    "replay-oracle": (0.8, 0.7, 0.5, 0.9, 0.8, 0.7),
    "bc-guapo-1": (0.3, 0.3, 0.0, 0.5, 0.2, 0.1),
    "bc-guapo-10": (0.7, 0.8, 0.1, 0.8, 0.6, 0.7),
}
TABLE_I_MEAN_STD = {
    "replay-oracle": (0.73, 0.12),
    "bc-guapo-1": (0.23, 0.16),
    "bc-guapo-10": (0.62, 0.24),
}

# What the plots without printed values show (Sec. IV-B/C/D), quoted in the reports.
FIG4_FINDING = (
    "With 1 demonstration per object: BC lowest, VINN poor, BC-GUAPO much better than VINN, the "
    "method best by a wide margin. With 10: VINN clearly above BC; the method still best."
)
FIG5_FINDING = "DINO ViT features retrieve the intra-class object's class best (ahead of CLIP, "
FIG5_FINDING += "R3M and ResNet-50)."
FIG6_FINDING = (
    "Every baseline loses more from training to unseen objects than the method (the decrease "
    "is 'much less steep' for retrieval with alignment)."
)
