from glob import glob

from setuptools import find_packages, setup

package_name = 'ubhand_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # The graph's parameters files, channel maps and trajectories, found from any
        # working directory as config/<file> (ubhand_description.core.validation).
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='tendon-robots maintainers',
    maintainer_email='maintainers@tendon-robots.invalid',
    description='Bring-up: the whole graph in one process on simulated time, the demos and their scenarios.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'chain = ubhand_bringup.chain:main',
            'tasks = ubhand_bringup.tasks:main',
            'demo = ubhand_bringup.device_demo:main',
            'dlr_demo = ubhand_bringup.demo:main',
            'hand_demo = ubhand_bringup.hand_demo:main',
            'two_link_demo = ubhand_bringup.two_link_demo:main',
            'identification_demo = ubhand_bringup.identification_demo:main',
        ],
    },
)
