"""Supervised vision for ch05 (Sampedro et al. §4.3.2, §5.2): synthetic bucket/background images,
HOG + linear classifiers (scikit-image, scikit-learn) and the eight CNNs of Table 2 (torch).

Modules: :mod:`navlab.vision.synthetic` (images, augmentation, splits), :mod:`navlab.vision.hog`
(HOG features, L2R-LR and L-SVM with C by 5-fold cross-validation), :mod:`navlab.vision.cnn`
(Table 2 architectures, training with early stopping, timing).
"""
