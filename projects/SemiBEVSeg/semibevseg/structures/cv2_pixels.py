"""cv2's pixel convention: cv2 puts pixel centres on integers, the project on i + 0.5 (u_cv2 = u - 0.5)."""
import numpy as np

CONTINUOUS_TO_CV2 = np.array([[1.0, 0.0, -0.5], [0.0, 1.0, -0.5], [0.0, 0.0, 1.0]])


def homography_to_cv2(homography: np.ndarray) -> np.ndarray:
    """A 3 x 3 homography between continuous pixels, expressed in cv2's pixels (e.g. for ``warpPerspective``).

    Args:
        homography: 3 x 3, mapping continuous pixels (centres at i + 0.5) to continuous pixels.

    Returns:
        The 3 x 3 homography mapping cv2 pixels (centres at i) to cv2 pixels.
    """
    return CONTINUOUS_TO_CV2 @ homography @ np.linalg.inv(CONTINUOUS_TO_CV2)
