"""The pure part of the trusted-publisher check (rov_msgs_py.node_utils.CommandSource)."""

from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.node_utils import node_name_check, resolve_node_name, source_verdict

ALLOC = f'{c.DEFAULT_NAMESPACE}/{c.COMMAND_SOURCE_DEFAULT}'


def test_node_names():
    for ok in ('', 'thrust_allocator', '/rov/thrust_allocator', '/a/b/_c1'):
        assert node_name_check(ok) is None, ok
    for bad in ('rov/thrust_allocator', '/', 'thrust-allocator', '1abc', '/rov//x', 3):
        assert node_name_check(bad), bad
    assert resolve_node_name('thrust_allocator', '/rov') == ALLOC
    assert resolve_node_name('x', '/') == '/x'
    assert resolve_node_name('/other/x', '/rov') == '/other/x'
    assert resolve_node_name('', '/rov') == ''


def test_source_verdict():
    pubs = {ALLOC, '/rov/rogue'}
    assert source_verdict(ALLOC, ALLOC, pubs) is None
    assert 'not /rov/thrust_allocator' in source_verdict('/rov/rogue', ALLOC, pubs)
    assert 'unnamed' in source_verdict('', ALLOC, pubs)
    # names the allocator, but the graph has no allocator publishing (e.g. a replayed record)
    assert 'does not publish' in source_verdict(ALLOC, ALLOC, {'/rov/rogue'})
    assert source_verdict('', '', set()) is None  # check disabled
    # a publisher whose node name is not discovered yet may be the allocator: its first
    # commands pass; another sender's do not
    assert source_verdict(ALLOC, ALLOC, {'/rov/rogue'}, unresolved=True) is None
    assert 'not /rov/thrust_allocator' in source_verdict('/rov/rogue', ALLOC, set(), True)


def test_command_names_its_sender():
    m = cv.thruster_command_to_msg(1.0, [0.0] * 6, source=ALLOC)
    assert m.header.frame_id == ALLOC
    assert cv.thruster_command_to_msg(1.0, [0.0] * 6).header.frame_id == ''
