"""analysis/identification.py: the identified overlay as a parameter file."""

from movingmass_ros.analysis.identification import overlay_yaml
from movingmass_ros.core import identify as idf


def test_the_overlay_is_a_ros_parameter_file_of_the_fitted_values(tmp_path):
    from movingmass_ros import params

    found = idf.Identified({'beam.damping_ratio': 0.04, 'shaker.force_constant': 9.2}, {}, (), (), 9.2, 0.0, 1e4, 0.0)
    path = tmp_path / 'identified.yaml'
    path.write_text(overlay_yaml(found))
    assert params.read_parameter_file(path) == {'beam.damping_ratio': 0.04, 'shaker.force_constant': 9.2}
