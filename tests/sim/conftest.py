import pytest


@pytest.fixture(scope="session")
def maker():
    from sim.frames import FrameMaker

    fm = FrameMaker()
    yield fm
    fm.close()
