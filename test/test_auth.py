"""auth: the control path's messages carry an HMAC of every field; the key file is made once."""

import stat
import threading

import pytest
from movingmass_interfaces.msg import BeamDeflection, LoadPassage, ModalState, ShakerCommand

from movingmass_ros.auth import Authenticator, load_key
from movingmass_ros.errors import ConfigError


def test_a_signed_message_checks_and_any_change_of_a_field_or_topic_or_key_is_caught(tmp_path):
    auth = Authenticator(load_key(str(tmp_path / 'k')))
    cmd = ShakerCommand(tick=7, voltage=1.25, gain=[1.0, 2.0, 3.0], reason='ok')
    cmd.header.stamp.sec, cmd.header.stamp.nanosec = 12, 345
    auth.sign('/shaker/command', cmd)
    assert len(bytes(cmd.auth)) == 16 and auth.problem('/shaker/command', cmd) == ''
    assert 'does not match' in auth.problem('/beam/deflection', cmd)         # a tag is bound to its topic
    for change in (lambda m: setattr(m, 'voltage', 1.2500001), lambda m: setattr(m, 'tick', 8),
                   lambda m: setattr(m.header.stamp, 'nanosec', 346), lambda m: m.gain.__setitem__(2, 3.5),
                   lambda m: setattr(m, 'stale', True)):
        altered = ShakerCommand()
        for name in ShakerCommand.get_fields_and_field_types():
            setattr(altered, name, getattr(cmd, name))
        altered.header.stamp.sec, altered.header.stamp.nanosec = 12, 345
        altered.gain = list(cmd.gain)
        change(altered)
        assert 'does not match' in auth.problem('/shaker/command', altered)
    other = Authenticator(load_key(str(tmp_path / 'other')))
    assert 'does not match' in other.problem('/shaker/command', cmd)
    assert 'no auth tag' in auth.problem('/load/passage', LoadPassage(passage_id=1, speed=0.3))
    w = auth.sign('/beam/deflection', BeamDeflection(tick=1, deflection=[1e-3, float('nan')], valid=[True, False]))
    assert auth.problem('/beam/deflection', w) == ''


def test_no_key_file_means_no_authentication():
    auth = Authenticator(load_key(''))
    assert not auth.enabled and auth.problem('/shaker/command', ShakerCommand()) == ''
    assert len(bytes(auth.sign('/shaker/command', ShakerCommand()).auth)) == 0


def test_the_key_file_is_created_once_with_mode_0600_by_whichever_node_comes_first(tmp_path):
    path = tmp_path / 'keys' / 'control.key'
    keys = []
    threads = [threading.Thread(target=lambda: keys.append(load_key(str(path)))) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(set(keys)) == 1 and len(keys[0]) == 32
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert sorted(p.name for p in path.parent.iterdir()) == ['control.key']   # no temporary file left


def test_a_key_file_that_cannot_hold_a_key_is_a_config_error_naming_it(tmp_path):
    short = tmp_path / 'short.key'
    short.write_bytes(b'abc')
    with pytest.raises(ConfigError, match=r'security\.key_file.*3 bytes'):
        load_key(str(short))
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    with pytest.raises(ConfigError, match=r'security\.key_file'):
        load_key(str(blocker / 'control.key'))


def test_a_message_read_back_from_a_bag_checks_like_the_one_published(tmp_path):
    from rclpy.serialization import serialize_message

    from movingmass_ros.io.bag import typestore

    auth = Authenticator(load_key(str(tmp_path / 'k')))
    w = BeamDeflection(tick=3, sensor_position=[0.15, 0.25], deflection=[-1e-3, 2e-4], valid=[True, False],
                       sample_count=[1, 0])
    w.header.stamp.sec, w.header.frame_id = 5, 'beam'
    auth.sign('/beam/deflection', w)
    store = typestore()
    back = store.deserialize_cdr(serialize_message(w), 'movingmass_interfaces/msg/BeamDeflection')
    assert auth.problem('/beam/deflection', back) == ''
    back.tick = 4
    assert 'does not match' in auth.problem('/beam/deflection', back)
    cmd = auth.sign('/shaker/command', ShakerCommand(tick=2, voltage=-0.0, gain=[float('nan'), 1.0], mode=2))
    back = store.deserialize_cdr(serialize_message(cmd), 'movingmass_interfaces/msg/ShakerCommand')
    assert auth.problem('/shaker/command', back) == ''        # constants (MODE_TV, ...) are not fields


def _tagged_messages():
    w = BeamDeflection(tick=2**40 + 3, sensor_position=[0.15, 0.25, 0.35], deflection=[-1e-3, float('nan'), 2.5e-300],
                       valid=[True, False, True], sample_count=[1, 0, 65535])
    w.header.stamp.sec, w.header.stamp.nanosec, w.header.frame_id = 5, 999_999_999, 'beam \u00fc'
    return [
        ('/beam/deflection', w, '8bafe9ef97a0d31566af094afdb01eb4'),
        ('/beam/modal_state', ModalState(tick=9, q=[1.0, -0.0, float('inf')], q_dot=[2.0, 3.0, -4.0],
                                         sensor_index=[0, 2], status='ok'), 'a2011d4d1c9a916595f6f8a61af9ff32'),
        ('/shaker/command', ShakerCommand(tick=2, voltage=-0.0, gain=[float('nan'), 1.0], mode=2),
         '8196a135eba5dbc273aafde9e8c908fd'),
        ('/load/passage', LoadPassage(passage_id=3, speed=0.3, valid=False, reason='gate 2 without gate 1',
                                      mass=float('nan')), 'b11b950bbb4e71d70ff1ca212fa08b7c'),
        ('/beam/modal_state', ModalState(tick=1), '26f600863d4397bc7349140e0fd36a8b'),
    ]


@pytest.mark.parametrize('index', range(5))
def test_the_tag_is_the_one_recorded_bags_carry(index):
    """The byte form a tag covers never changes: the tags below were computed by the first implementation
    (field by field, one part per array item), so a bag signed by any version still checks; also for the
    message rosbags decodes from the CDR (numpy arrays where rclpy has array.array)."""
    from rclpy.serialization import serialize_message

    from movingmass_ros.io.bag import typestore

    topic, msg, tag = _tagged_messages()[index]
    auth = Authenticator(bytes(range(32)))
    assert bytes(auth.sign(topic, msg).auth).hex() == tag
    if getattr(msg, 'q', [1.0]):   # (rosbags misreads an empty float64[] with fields after it: test/io/test_bag.py)
        back = typestore().deserialize_cdr(serialize_message(msg), f'movingmass_interfaces/msg/{type(msg).__name__}')
        assert auth.problem(topic, back) == ''
