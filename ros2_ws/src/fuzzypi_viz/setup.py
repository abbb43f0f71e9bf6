from setuptools import find_packages, setup

package_name = 'fuzzypi_viz'
CONFIG = '../../../config/'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # The project's config/ (one source of truth) installed into this package's share, so an
        # installed node finds its files through the ament index (fuzzypi_common.paths).
        (
            'share/' + package_name + '/config',
            [
                CONFIG + name
                for name in ('robot.yaml', 'sim.yaml', 'foxglove.yaml', 'foxglove_layout.json')
            ],
        ),
        ('share/' + package_name + '/urdf', ['../../../urdf/thor_rd.urdf']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='fuzzypi maintainers',
    maintainer_email='maintainers@fuzzypi.dev',
    description=(
        'See the robot: frame transforms, robot description and markers of a run for bags and '
        'Foxglove, and a live Foxglove WebSocket bridge.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'foxglove_bridge = fuzzypi_viz.bridge:main',
            'foxglove_layout = fuzzypi_viz.layout:main',
        ],
    },
)
