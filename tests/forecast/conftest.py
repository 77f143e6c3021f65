import pytest

from policy.synthetic.agents import SyntheticConfig, make_agents, simulate_agents


@pytest.fixture(scope="session")
def synthetic_train():
    return simulate_agents(make_agents(120, random_state=1), random_state=2)


@pytest.fixture(scope="session")
def synthetic_test():
    return simulate_agents(make_agents(30, config=SyntheticConfig.test(), random_state=3),
                    random_state=4)
