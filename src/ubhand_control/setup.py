from setuptools import find_packages, setup

package_name = 'ubhand_control'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='tendon-robots maintainers',
    maintainer_email='maintainers@tendon-robots.invalid',
    description='Kinematics task, joint control task, set-point sources, and the whole graph in one process (lockstep runs, the demo).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'kinematics = ubhand_control.nodes.kinematics_node:main',
            'joint_control = ubhand_control.nodes.joint_control_node:main',
            'trajectory = ubhand_control.nodes.trajectory_node:main',
            'glove = ubhand_control.nodes.glove_node:main',
            'dlr_demo = ubhand_control.demo:main',
            'hand_demo = ubhand_control.hand_demo:main',
            'dlr_identify = ubhand_control.identify:main',
        ],
    },
)
